"""``python -m qcsac.train``: train QC-SAC or a baseline on the benchmark (docs/learners.md).

python -m qcsac.train --method qcsac --ablation full --seed 0 --episodes 3000 --out runs/qcsac-0
python -m qcsac.train --resume runs/qcsac-0                 # continue from its last checkpoint
python -m qcsac.train --resume runs/qcsac-0 --episodes 5000 # ... and extend it
python -m qcsac.train --method sac --qnfd --sddu ...        # paper Fig. 7b: QNfD + SDDU on SAC

A mistake in the command (an unknown config key, a missing demo file, a device this
machine lacks, settings that could never take a gradient step, a folder that cannot be
written, a flag that conflicts with a resumed run) is one line on stderr and exit
status 2, before anything is written. Ctrl-C or SIGTERM writes a checkpoint and exits
with 128 + the signal's number, as a shell reports it: 130 for Ctrl-C, 143 for SIGTERM.

One torch thread per process by default (--threads): a run's matmuls are small. To use
two cores, run two processes of one thread each: a second thread in one process gains
little on a quiet machine and loses most of its speed when another job holds a core
(measured: docs/learners.md, "Threads and the precision guard").
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
from pathlib import Path
from typing import Any

from qcsac._cli import Parser, UsageError, add_threads, plain, run
from qcsac._memory import check_fits
from qcsac.learn import flags
from qcsac.learn.settings import RESUMABLE, TrainSettings, field_docs
from qcsac.run_folder import CHECKPOINT, POLICY, write_summary
from qcsac.sim import ACTION_SIZE, OBSERVATION_SIZE, check_num_envs

PROG = "python -m qcsac.train"
BYTES_PER_TRANSITION = 4 * (2 * OBSERVATION_SIZE + ACTION_SIZE + 2)
"""Replay memory per transition: float32 s, s′, a, r and done (the default config's observations)."""


class _HelpFormatter(argparse.RawDescriptionHelpFormatter):
    def _split_lines(self, text: str, width: int) -> list[str]:
        import textwrap

        return textwrap.wrap(text, width, break_on_hyphens=False)


def build_parser() -> argparse.ArgumentParser:
    """Every :class:`TrainSettings` field as an option, its help the field's own docstring."""
    paragraphs = (__doc__ or "").strip().split("\n\n")
    parser = Parser(
        prog=PROG,
        # The first paragraph and the last (why one thread), which --threads' help points to.
        description=f"{paragraphs[0]}\n\n{paragraphs[-1]}",
        formatter_class=_HelpFormatter,
        epilog=f"With --resume only {', '.join(flags.flag(n) for n in RESUMABLE)} may change.",
    )
    docs = field_docs()
    defaults = TrainSettings()
    for f in dataclasses.fields(TrainSettings):
        default = getattr(defaults, f.name)
        shown = "from --method and --ablation" if f.name in ("qnfd", "sddu") else json.dumps(default)
        if f.name == "demos":
            shown = "the built-in set"
        help_text = f"{plain(docs[f.name])} (default: {shown})"
        if f.name == "precision":
            help_text += "; auto: bf16 where this CPU runs it faster (measured), else fp32"
        if f.name == "update_path":
            help_text += (
                "; auto: fused where it is at least 1.1x faster on this CPU (measured), else eager. "
                "Not given: auto for a v3 run on the CPU in fp32 of at least 200 episodes, else eager"
            )
        kwargs = flags.argument(f.name)
        if f.name in ("precision", "update_path"):  # resolved to a TrainSettings value before the run starts
            kwargs["choices"] = (*kwargs["choices"], "auto")
        # SUPPRESS: only flags actually given reach the settings, so a resume can tell them apart.
        kwargs.update(default=argparse.SUPPRESS, help=help_text.replace("%", "%%"))
        parser.add_argument(flags.flag(f.name), **kwargs)
    parser.add_argument("--out", type=Path, help="run directory (default: runs/METHOD-ABLATION-SEED)")
    parser.add_argument("--force", action="store_true", help="replace a run already in --out (default: refuse)")
    parser.add_argument("--resume", type=Path, metavar="DIR", help="continue the run in DIR from its last checkpoint")
    parser.add_argument(
        "--json", type=Path, metavar="PATH", help="also write the run's summary here as JSON (default: none)"
    )
    add_threads(parser, "torch", default=1)
    parser.add_argument(
        "--force-precision", action="store_true", help="train in bf16 even where this CPU has no bf16 matrix units"
    )
    return parser


def network_bytes(hidden: int) -> int:
    """Memory of the networks at width ``hidden``: the actor and the twin critics with their
    gradients and Adam's two moments, and the target critics [bytes, float32]."""
    actor = hidden * hidden + (OBSERVATION_SIZE + 6) * hidden
    critics = 2 * (hidden * hidden + (OBSERVATION_SIZE + 5) * hidden)
    return 4 * (4 * (actor + critics) + critics)


def check_memory(given: dict[str, Any]) -> None:
    """A replay buffer, a width or a batch larger than this machine's memory is a mistake,
    not a crash later: checked before anything is allocated (``given``: train's settings)."""
    buffer_size = int(given.get("buffer_size", flags.DEFAULTS.buffer_size))
    hidden = int(given.get("hidden", flags.DEFAULTS.hidden))
    check_fits(f"--buffer-size {buffer_size} (the replay buffer alone)", buffer_size * BYTES_PER_TRANSITION)
    check_fits(f"--hidden {hidden} (the networks and their optimiser state)", network_bytes(hidden))
    check_num_envs(int(given.get("num_envs", flags.DEFAULTS.num_envs)), "--num-envs")


def check_out(out: Path) -> None:
    """The run folder can be made and written: not a file, not under one, not read-only."""
    for parent in (out, *out.parents):
        if parent.exists() and not parent.is_dir():
            raise UsageError(f"--out {out}: {parent} is a file, not a folder")
        if parent.exists():
            if not os.access(parent, os.W_OK):
                raise UsageError(f"--out {out}: {parent} cannot be written")
            return


def resolve_precision(given: dict[str, Any], force: bool) -> dict[str, Any] | None:
    """Applies the device and precision guards; returns the measured check (recorded in
    config.json) or None.

    The device comes first: a missing GPU is the mistake whatever the CPU. ``auto`` becomes
    bf16 only where a short matmul check on the device says it is faster; bf16 on a device
    without bf16 matrix units is refused unless ``force``, naming the measured slowdown."""
    from qcsac.learn import hardware

    device = given.get("device", "cpu")
    hardware.check_device(device)  # a ValueError: one line, exit 2
    precision = given.get("precision")
    if precision not in ("auto", "bf16"):
        return None
    check = hardware.bf16_check(device)
    if precision == "auto":
        given["precision"] = "bf16" if check["bf16_speedup"] >= hardware.BF16_MIN_SPEEDUP else "fp32"
        check["chose"] = given["precision"]
    elif not check["units"] and not force:
        units = "bf16 support" if device.startswith("cuda") else "bf16 matrix units (AMX or AVX512-BF16)"
        kind = "GPU" if device.startswith("cuda") else "CPU"
        raise UsageError(
            f"--precision bf16: this {kind} ({check['device']}) has no {units}; a bf16 matmul measured "
            f"{1 / check['bf16_speedup']:.1f}x slower than fp32 here; use --precision fp32, "
            "or --force-precision to train in bf16 anyway"
        )
    return check


def resolve_update_path(given: dict[str, Any]) -> dict[str, Any] | None:
    """Resolves ``auto``, given or the default, to a path; returns the measured check
    (recorded in config.json) or None. Given no path, new work (v3, CPU, fp32, long enough
    to repay the check: ``update_check.unmeasured_default``) is measured as ``auto`` is, so
    the fused step is its default wherever it pays; every other run keeps eager."""
    from qcsac.learn import update_check

    by_default = "update_path" not in given
    eager = TrainSettings(**{**given, "update_path": "eager"})
    if by_default and update_check.unmeasured_default(eager) is not None:
        return None
    if given.get("update_path", "auto") != "auto":
        return None
    check = update_check.measure(eager)
    check["by_default"] = by_default
    given["update_path"] = check["chose"]
    return check


def _trainer(args: argparse.Namespace, given: dict[str, Any]) -> Any:
    from qcsac.learn import checkpoint, run_lock
    from qcsac.learn.settings import resume_settings
    from qcsac.learn.trainer import Trainer

    if args.resume is not None:
        if args.out is not None or args.force:
            raise UsageError("--resume continues the run in its own folder; --out and --force do not apply")
        run_lock.check_free(args.resume)
        state = checkpoint.load_latest(args.resume / CHECKPOINT)
        settings = resume_settings(state, given)
        check_memory(settings.to_dict())
        return Trainer(settings, args.resume, resume=state, threads=args.threads)
    check_memory(given)
    precision_check = resolve_precision(given, args.force_precision)
    update_path_check = resolve_update_path(given)
    settings = TrainSettings(**given)
    out = args.out or Path("runs") / f"{settings.method}-{settings.ablation}-{settings.seed}"
    check_out(out)
    return Trainer(
        settings,
        out,
        force=args.force,
        threads=args.threads,
        precision_check=precision_check,
        update_path_check=update_path_check,
    )


def _main(argv: list[str] | None = None) -> int:
    from qcsac.learn.trainer import TrainingDivergedError, TrainingInterruptedError

    parser = build_parser()
    args = parser.parse_args(argv)
    import torch

    torch.set_num_threads(args.threads)
    setting_names = {f.name for f in dataclasses.fields(TrainSettings)}
    given = {k: v for k, v in vars(args).items() if k in setting_names}
    try:
        trainer = _trainer(args, given)
    except (FileNotFoundError, FileExistsError):
        raise  # already one line naming the file
    except OSError as err:  # a folder that cannot be made or written
        where = err.filename or args.out or args.resume
        raise UsageError(" ".join(f"{err.strerror or err}: {where}".split())) from None
    print(opening(trainer), flush=True)
    try:
        summary = trainer.run(progress=True)
    except TrainingDivergedError as e:
        print(f"{PROG}: error: {e}", file=sys.stderr)
        return 1
    except TrainingInterruptedError as e:
        print(f"{PROG}: stopped: {e}", file=sys.stderr)
        return 128 + e.signum  # a shell's status for a stop by that signal: 130 for Ctrl-C, 143 for SIGTERM
    summary |= {
        "out": str(trainer.out),
        "policy": str(trainer.out / POLICY),
        "held_out_episode": None if trainer.last_eval is None else trainer.last_eval[0],
        "held_out_success_rate": None if trainer.last_eval is None else trainer.last_eval[1],
    }
    print(closing(summary, trainer.settings))
    if args.json is not None:
        write_summary(args.json, summary)
    return 0


def opening(trainer: Any) -> str:
    """What the run is, where it goes, and (once) a resume's episode and auto's precision."""
    s, out = trainer.settings, trainer.out
    name = f"{s.method} {s.ablation}" if s.method == "qcsac" else s.method
    lines = [f"{name}, seed {s.seed}, {s.episodes} episodes in {out} (settings: {out / 'config.json'})"]
    if trainer.episodes_done:
        lines.append(f"resuming from episode {trainer.episodes_done} (env step {trainer.env_steps})")
    check = (trainer.precision_check or {}) if trainer.episodes_done == 0 else {}
    if "chose" in check:
        lines.append(
            f"--precision auto: {check['chose']} "
            f"(a bf16 matmul measured {check['bf16_speedup']:.2f}x fp32's speed here)"
        )
    path_check = (trainer.update_path_check or {}) if trainer.episodes_done == 0 else {}
    if "fused_speedup" in path_check:
        how = "the v3 default, measured" if path_check["by_default"] else "--update-path auto"
        lines.append(
            f"update path: {path_check['chose']} ({how}: the fused step ran "
            f"{path_check['fused_speedup']:.2f}x eager's speed here; --update-path eager keeps autograd)"
        )
    return "\n".join(lines)


def closing(summary: dict[str, Any], settings: TrainSettings) -> str:
    """The run's end in plain lines: what it did, its last held-out score, its policy, what next."""
    wall = summary["wall_s"]
    took = f"{wall:.1f} s" if wall < 120 else f"{wall / 60:.1f} min"
    lines = [
        f"trained {summary['episodes']} episodes ({summary['env_steps']} env steps, "
        f"{summary['updates']} gradient steps) in {took}",
    ]
    if summary["held_out_success_rate"] is None:
        lines.append(f"held-out success: not measured (--eval-every {settings.eval_every})")
    else:
        lines.append(
            f"held-out success: {100 * summary['held_out_success_rate']:.1f}% of {settings.eval_episodes} scenarios "
            f"(episode {summary['held_out_episode']})"
        )
    lines += [f"policy: {summary['policy']}", f"next: python -m qcsac.evaluate {summary['out']}"]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """Entry point: one-line errors (exit 2), Ctrl-C 130 and SIGTERM 143 (``--debug`` shows the traceback)."""
    return run(_main, argv, PROG)


if __name__ == "__main__":
    sys.exit(main())
