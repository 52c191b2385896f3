"""``python -m qcsac.train``: train QC-SAC or a baseline on the benchmark (docs/learners.md).

python -m qcsac.train --method qcsac --ablation full --seed 0 --episodes 3000 --out runs/qcsac-0
python -m qcsac.train --resume runs/qcsac-0                 # continue from its last checkpoint
python -m qcsac.train --resume runs/qcsac-0 --episodes 5000 # ... and extend it
python -m qcsac.train --method sac --qnfd --sddu ...        # paper Fig. 7b: QNfD + SDDU on SAC

A mistake in the command (an unknown config key, a missing demo file, a device this
machine lacks, a flag that conflicts with a resumed run) is one line on stderr and exit
code 2, before anything is written; so is Ctrl-C or SIGTERM, after a checkpoint.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import traceback
from pathlib import Path
from typing import Any, NoReturn

from qcsac.learn import checkpoint
from qcsac.learn.settings import ABLATIONS, METHODS, PRECISIONS, RESUMABLE, TrainSettings, field_docs
from qcsac.learn.trainer import Trainer, TrainingDivergedError, TrainingInterruptedError, resume_settings
from qcsac.run_folder import CHECKPOINT

SWITCHES = ("qnfd", "sddu", "fer")
CHOICES = {"method": METHODS, "ablation": ABLATIONS, "device": ("cpu", "cuda"), "precision": PRECISIONS}


class _HelpFormatter(argparse.RawDescriptionHelpFormatter):
    def _split_lines(self, text: str, width: int) -> list[str]:
        import textwrap

        return textwrap.wrap(text, width, break_on_hyphens=False)


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see --help)\n")


def build_parser() -> argparse.ArgumentParser:
    """Every :class:`TrainSettings` field as an option, its help the field's own docstring."""
    parser = _Parser(
        prog="python -m qcsac.train",
        description=(__doc__ or "").split("\n\n")[0],
        formatter_class=_HelpFormatter,
        epilog=f"With --resume only {', '.join('--' + n.replace('_', '-') for n in RESUMABLE)} may change.",
    )
    docs = field_docs()
    defaults = TrainSettings()
    for f in dataclasses.fields(TrainSettings):
        flag = f"--{f.name.replace('_', '-')}"
        default = getattr(defaults, f.name)
        shown = "from --method and --ablation" if f.name in ("qnfd", "sddu") else json.dumps(default)
        if f.name == "demos":
            shown = "the built-in set"
        help_text = f"{docs[f.name].replace('``', '')} (default: {shown})"
        # SUPPRESS: only flags actually given reach the settings, so a resume can tell them apart.
        kwargs: dict[str, Any] = {"default": argparse.SUPPRESS, "help": help_text}
        if f.name in SWITCHES:
            kwargs["action"] = argparse.BooleanOptionalAction
        elif f.name == "config":
            kwargs.update(type=json.loads, metavar="JSON")
        elif f.name in CHOICES:
            kwargs["choices"] = CHOICES[f.name]
        elif f.name == "demos":
            kwargs["metavar"] = "PATH"
        else:
            kwargs["type"] = type(default)
        parser.add_argument(flag, **kwargs)
    parser.add_argument("--out", type=Path, help="run directory (default: runs/METHOD-ABLATION-SEED)")
    parser.add_argument("--force", action="store_true", help="replace a run already in --out (default: refuse)")
    parser.add_argument("--resume", type=Path, metavar="DIR", help="continue the run in DIR from its last checkpoint")
    parser.add_argument("--json", type=Path, metavar="PATH", help="write the summary here (default: stdout only)")
    parser.add_argument("--debug", action="store_true", help="show the traceback of an error (default: one line)")
    return parser


def _trainer(args: argparse.Namespace, given: dict[str, Any]) -> Trainer:
    if args.resume is not None:
        if args.out is not None or args.force:
            raise ValueError("--resume continues the run in its own folder; --out and --force do not apply")
        state = checkpoint.load_latest(args.resume / CHECKPOINT)
        return Trainer(resume_settings(state, given), args.resume, resume=state)
    settings = TrainSettings(**given)
    out = args.out or Path("runs") / f"{settings.method}-{settings.ablation}-{settings.seed}"
    return Trainer(settings, out, force=args.force)


def main(argv: list[str] | None = None) -> int:
    """Entry point."""
    args = build_parser().parse_args(argv)
    setting_names = {f.name for f in dataclasses.fields(TrainSettings)}
    given = {k: v for k, v in vars(args).items() if k in setting_names}
    try:
        trainer = _trainer(args, given)
        print(json.dumps(trainer.settings.to_dict(), sort_keys=True), flush=True)
        summary = trainer.run(progress=True)
    except TrainingDivergedError as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    except (ValueError, FileNotFoundError, TrainingInterruptedError, KeyboardInterrupt) as e:
        if args.debug:
            traceback.print_exc()
        message = str(e) or "interrupted"
        print(f"{'stopped' if isinstance(e, (TrainingInterruptedError, KeyboardInterrupt)) else 'error'}: {message}",
              file=sys.stderr)  # fmt: skip
        return 2
    summary["out"] = str(trainer.out)
    print(json.dumps(summary))
    if args.json is not None:
        args.json.write_text(json.dumps(summary, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
