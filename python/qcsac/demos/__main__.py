"""``python -m qcsac.demos``: run the demonstrator and write a demonstration set.

    python -m qcsac.demos --episodes 200 --seed 0 --out demos.npz --json summary.json

The summary is SPEC §9's {"episodes", "steps", "success_rate", "outcomes"} plus the mean
episode length and return. ``--set NAME=VALUE`` changes a ``DemonstratorSettings`` field
(VALUE is JSON: ``--set reaction_delay_steps=[0,0]``), ``--competent`` switches every
imperfection off, ``--config JSON`` overrides simulator settings, ``--minari DIR`` also
writes a Minari copy.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from qcsac.demos.generate import generate
from qcsac.demos.minari_export import to_minari
from qcsac.demos.settings import DemonstratorSettings
from qcsac.demos.storage import save


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    """The command line."""
    parser = argparse.ArgumentParser(prog="python -m qcsac.demos", description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=200, help="episodes to record (default 200)")
    parser.add_argument("--seed", type=int, default=0, help="seed of scenarios and driver (default 0)")
    parser.add_argument("--out", type=Path, required=True, help="demonstration file to write (.npz)")
    parser.add_argument("--json", type=Path, help="write the summary JSON here")
    parser.add_argument("--minari", type=Path, help="also export a Minari dataset folder here")
    parser.add_argument("--competent", action="store_true", help="switch every imperfection off")
    parser.add_argument(
        "--set", action="append", default=[], metavar="NAME=VALUE", help="a DemonstratorSettings field (JSON value)"
    )
    parser.add_argument(
        "--config", type=json.loads, help='simulator overrides as JSON, e.g. \'{"road": {"lanes": 4}}\''
    )
    parser.add_argument("--num-envs", type=int, default=256, help="episodes stepped together (default 256)")
    parser.add_argument("--threads", type=int, help="simulator threads (default: all cores)")
    return parser.parse_args(argv)


def settings_from(args: argparse.Namespace) -> DemonstratorSettings:
    """The demonstrator settings the arguments ask for."""
    settings = DemonstratorSettings()
    if args.competent:
        settings = settings.competent()
    changes: dict[str, Any] = {}
    for item in args.set:
        name, sep, value = item.partition("=")
        if not sep:
            raise SystemExit(f"--set takes NAME=VALUE, got {item!r}")
        try:
            changes[name] = json.loads(value)
        except json.JSONDecodeError as err:
            raise SystemExit(f"--set {name}: {value!r} is not JSON ({err})") from err
    return DemonstratorSettings.from_dict({**settings.to_dict(), **changes}) if changes else settings


def main(argv: list[str] | None = None) -> int:
    """Runs the command; returns the exit status."""
    args = parse_args(argv)
    settings = settings_from(args)
    dataset = generate(args.episodes, args.seed, settings, args.config, num_envs=args.num_envs, threads=args.threads)
    save(args.out, dataset)
    if args.minari is not None:
        to_minari(dataset, args.minari)
    summary = {
        **dataset.summary(),
        "mean_steps": dataset.num_steps / max(dataset.num_episodes, 1),
        "mean_return": dataset.mean_return,
        "out": str(args.out),
    }
    text = json.dumps(summary, indent=2)
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(text + "\n")
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
