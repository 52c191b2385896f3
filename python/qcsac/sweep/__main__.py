"""``python -m qcsac.sweep``: many training runs at once, resumable (see :mod:`qcsac.sweep`).

python -m qcsac.sweep --root runs/fig7c --ablations full no-sddu no-qnfd none --seeds 0 1 2 --set episodes=3000
python -m qcsac.sweep --root runs/fig7b --file runs.toml --json runs/fig7b.json
python -m qcsac.sweep --root /shared/runs --seeds 0 1 2 3 --backend ray --address auto
"""

from __future__ import annotations

import argparse
import os
import shlex
import signal
import sys
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from types import FrameType

from qcsac._cli import INTERRUPTED, Parser, UsageError, add_threads, run
from qcsac._io import write_json
from qcsac.learn.settings import ABLATIONS, METHODS
from qcsac.sweep import grid, report, rundir
from qcsac.sweep.grid import RunSpec
from qcsac.sweep.progress import ProgressView
from qcsac.sweep.runner import RunResult, command

PROG = "python -m qcsac.sweep"
BROKEN = 1


def build_parser() -> Parser:
    """The sweep's options."""
    parser = Parser(
        prog=PROG,
        description="Many independent python -m qcsac.train runs, resumable, on this machine or a Ray cluster.",
        epilog="examples:\n"
        + "\n".join("  " + line for line in (__doc__ or "").split("\n\n")[1].splitlines())
        + "\n\nexit status: 0 all finished, 1 a run broke, 130 interrupted, 2 a mistake in the command."
        " See docs/sweeps.md.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    runs = parser.add_argument_group("runs: a grid (methods × ablations × seeds) or --file")
    runs.add_argument(
        "--methods", nargs="+", choices=METHODS, metavar="M", help=f"learners: {' '.join(METHODS)} (default: qcsac)"
    )
    runs.add_argument(
        "--ablations",
        nargs="+",
        choices=ABLATIONS,
        metavar="A",
        help=f"QC-SAC ablations: {' '.join(ABLATIONS)}; the other methods run once per seed (default: full)",
    )
    runs.add_argument("--seeds", nargs="+", type=int, metavar="S", help="seeds (default: 0)")
    runs.add_argument("--file", type=Path, metavar="PATH", help="argument sets instead of a grid (.json, or .toml)")
    runs.add_argument(
        "--set",
        nargs="+",
        default=[],
        action="extend",
        metavar="KEY=VALUE",
        help="a training setting for every run, as train's option without '--' (episodes=20 fer=false "
        'config=\'{"road": {"friction": 1.0}}\'); overrides the file\'s',
    )
    parser.add_argument("--root", type=Path, required=True, help="the runs' folders are ROOT/NAME")
    parser.add_argument(
        "--workers",
        type=int,
        default=os.cpu_count() or 1,
        metavar="N",
        help="local: runs at once; ray without --address: the local Ray's CPUs (default: this machine's cores)",
    )
    add_threads(
        parser,
        "torch",
        default=1,
        help="torch threads of each run: train's --threads, OMP_NUM_THREADS and MKL_NUM_THREADS (default: 1)",
    )
    parser.add_argument("--backend", choices=("local", "ray"), default="local", help="where runs run (default: local)")
    parser.add_argument(
        "--address", metavar="ADDR", help="with --backend ray: the cluster to join (default: start a local Ray)"
    )
    parser.add_argument("--json", type=Path, metavar="PATH", help="write the sweep's summary here")
    parser.add_argument(
        "--progress-every",
        type=float,
        default=30.0,
        metavar="S",
        help="seconds between progress lines when stderr is not a terminal (default: 30; 0: none)",
    )
    parser.add_argument("--dry-run", action="store_true", help="list the runs, their states and commands; run nothing")
    return parser


def specs_from_args(parser: Parser, argv: list[str] | None) -> tuple[list[RunSpec], argparse.Namespace]:
    """The runs the command line asks for, and the parsed options."""
    args = parser.parse_args(argv)
    if args.workers < 1:
        raise UsageError("--workers must be at least 1")
    if args.address is not None and args.backend != "ray":
        raise UsageError("--address applies to --backend ray")
    extra = grid.parse_assignments(args.set)
    root = args.root.resolve()
    if args.file is not None:
        if args.methods or args.ablations or args.seeds:
            raise UsageError("--file lists the runs; --methods, --ablations and --seeds make a grid instead")
        specs = grid.read_file(args.file, extra, root)
    else:
        clash = sorted(set(extra) & set(grid.IDENTITY))
        if clash:
            raise UsageError(f"--set {clash[0]}= is part of the grid; use --{clash[0]}s")
        specs = grid.expand_grid(args.methods or ["qcsac"], args.ablations or ["full"], args.seeds or [0], extra, root)
    return specs, args


def _main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    specs, args = specs_from_args(parser, argv)
    began = {s.name: rundir.begin_state(s.out, s.target_episodes) for s in specs}
    if args.dry_run:
        for s in specs:
            line = "skip" if began[s.name] == "finished" else shlex.join(command(s, began[s.name], args.threads))
            print(f"{s.name}  {began[s.name]}  {line}")
        return 0
    view = ProgressView(specs, every_s=args.progress_every)
    results = {s.name: RunResult(s.name, "finished", "finished") for s in specs if began[s.name] == "finished"}
    for result in results.values():
        view.record(result)
    todo = [s for s in specs if s.name not in results]
    start = time.perf_counter()
    with _sigterm_as_interrupt():
        ran, interrupted = _run(todo, args, view) if todo else ([], False)
    view.close()
    results.update((r.name, r) for r in ran)
    ordered = [results[s.name] for s in specs]
    out = report.summary(specs, ordered, args.backend, args.root.resolve(), time.perf_counter() - start)
    if args.json is not None:
        write_json(args.json, out)
    if interrupted:
        return INTERRUPTED
    return BROKEN if out["totals"]["finished"] < len(specs) else 0


def _run(specs: list[RunSpec], args: argparse.Namespace, view: ProgressView) -> tuple[list[RunResult], bool]:
    """The runs on the chosen backend (imported only when used: Ray is an optional extra)."""
    if args.backend == "ray":
        from qcsac.sweep.ray_backend import run_ray

        return run_ray(specs, args.workers, args.threads, args.address, view)
    from qcsac.sweep.local import run_local

    return run_local(specs, args.workers, args.threads, view)


@contextmanager
def _sigterm_as_interrupt() -> Iterator[None]:
    """SIGTERM to the sweep stops it as Ctrl-C does: the running children checkpoint."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def interrupt(signum: int, frame: FrameType | None) -> None:
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGTERM, interrupt)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def main(argv: list[str] | None = None) -> int:
    """Entry point: 0 when every run finished, 1 when one broke, 130 when interrupted; a
    mistake in the command is one line on stderr and exit status 2 before anything runs."""
    return run(_main, argv, PROG)


if __name__ == "__main__":
    sys.exit(main())
