"""``python -m qcsac.demos``: run the demonstrator and write a demonstration set.

    python -m qcsac.demos --episodes 200 --seed 0 --out demos.npz --json summary.json

The summary is {"episodes", "steps", "success_rate", "outcomes"} plus the mean episode
length and return. ``--set NAME=VALUE`` changes a ``DemonstratorSettings`` field (VALUE
is JSON: ``--set reaction_delay_steps=[0,0]``), ``--competent`` switches every
imperfection off, ``--config JSON`` overrides simulator settings and ``--benchmark``
names the rules' version (v3 unless told). ``--minari DIR`` also writes a Minari copy at
DIR; ``--minari-id ID`` names it (default qcsac/OversteerAvoidance/demos-VERSION, of the
benchmark version) and, without ``--minari``, puts it in Minari's own datasets folder,
where ``minari.load_dataset(ID)`` and ``minari list local`` find it.
Everything is checked before anything is written: an existing ``--out`` file is replaced
only with ``--force``, and ``--episodes`` must be at least 1.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from qcsac._cli import Parser, UsageError, add_benchmark, add_threads, json_object, run
from qcsac._io import write_json
from qcsac.demos.generate import generate
from qcsac.demos.minari_export import check_dataset_id, default_dataset_id, minari_root, to_minari
from qcsac.demos.settings import DemonstratorSettings
from qcsac.demos.storage import save, target_problem, written
from qcsac.extras import require
from qcsac.sim import BatchSim

PROG = "python -m qcsac.demos"


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    """The command line."""
    parser = Parser(prog=PROG, description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=200, help="episodes to record (default 200)")
    parser.add_argument("--seed", type=int, default=0, help="seed of scenarios and driver (default 0)")
    parser.add_argument("--out", type=Path, required=True, help="demonstration file to write (.npz)")
    parser.add_argument("--force", action="store_true", help="replace an existing --out file (default: refuse)")
    parser.add_argument("--json", type=Path, help="write the summary JSON here")
    parser.add_argument("--minari", type=Path, help="also export a Minari dataset folder here")
    parser.add_argument(
        "--minari-id",
        help="Minari dataset id; alone, exports into Minari's datasets folder "
        f"(default {default_dataset_id('VERSION')}, VERSION being --benchmark's)",
    )
    parser.add_argument("--competent", action="store_true", help="switch every imperfection off")
    parser.add_argument(
        "--set", action="append", default=[], metavar="NAME=VALUE", help="a DemonstratorSettings field (JSON value)"
    )
    parser.add_argument(
        "--config", type=json_object, help='simulator overrides as JSON, e.g. \'{"road": {"lanes": 4}}\''
    )
    parser.add_argument("--num-envs", type=int, default=256, help="episodes stepped together (default 256)")
    add_threads(parser, "simulator")
    add_benchmark(parser)
    args = parser.parse_args(argv)
    if args.episodes < 1:
        parser.error(f"--episodes must be at least 1, got {args.episodes}")
    if (problem := target_problem(args.out, args.force)) is not None:
        parser.error(problem)
    return args


def settings_from(args: argparse.Namespace) -> DemonstratorSettings:
    """The demonstrator settings the arguments ask for."""
    settings = DemonstratorSettings()
    if args.competent:
        settings = settings.competent()
    changes: dict[str, Any] = {}
    for item in args.set:
        name, sep, value = item.partition("=")
        if not sep:
            raise UsageError(f"--set takes NAME=VALUE, got {item!r}")
        try:
            changes[name] = json.loads(value)
        except json.JSONDecodeError as err:
            raise UsageError(f"--set {name}: {value!r} is not JSON ({err.msg})") from err
    return DemonstratorSettings.from_dict({**settings.to_dict(), **changes}) if changes else settings


def minari_target(args: argparse.Namespace) -> tuple[Path, str] | None:
    """Where the Minari copy goes and its id, checked (Minari installed, id valid, folder new); None for none."""
    if args.minari is None and args.minari_id is None:
        return None
    require("minari", "minari", "--minari")
    require("h5py", "minari", "--minari")
    dataset_id = check_dataset_id(args.minari_id or default_dataset_id(args.benchmark))
    folder = args.minari if args.minari is not None else minari_root() / dataset_id
    if folder.exists():
        raise FileExistsError(f"{folder} exists; the Minari export writes a new dataset")
    return folder, dataset_id


def _main(argv: list[str] | None = None) -> int:
    """Runs the command; returns the exit status."""
    args = parse_args(argv)
    settings = settings_from(args)
    BatchSim(1, seed=0, config=args.config, threads=1)  # an invalid config fails before anything is written
    minari = minari_target(args)
    dataset = generate(
        args.episodes,
        args.seed,
        settings,
        args.config,
        num_envs=args.num_envs,
        threads=args.threads,
        benchmark=args.benchmark,
    )
    save(args.out, dataset)
    summary = written(dataset, args.out)
    if minari is not None:
        summary["minari"] = str(to_minari(dataset, minari[0], minari[1]))
        summary["minari_id"] = minari[1]
    if args.json is not None:
        write_json(args.json, summary)
    print(json.dumps(summary, indent=2))
    return 0


def main(argv: list[str] | None = None) -> int:
    """Entry point (``qcsac-demos``): one-line errors (exit 2), Ctrl-C 130."""
    return run(_main, argv, PROG)


if __name__ == "__main__":
    sys.exit(main())
