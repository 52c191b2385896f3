"""``python -m qcsac.train``: train QC-SAC or a baseline on the benchmark (SPEC §9).

python -m qcsac.train --method qcsac --ablation full --seed 0 --episodes 3000 --out runs/qcsac-0
python -m qcsac.train --resume runs/qcsac-0            # continue from its last checkpoint
python -m qcsac.train --method sac --qnfd --sddu ...   # Fig. 7b: QNfD + SDDU on SAC
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from pathlib import Path

from qcsac.learn.settings import ABLATIONS, METHODS, TrainSettings
from qcsac.learn.trainer import Trainer, TrainingDivergedError


def parse(argv: list[str] | None) -> tuple[TrainSettings, Path, bool, Path | None]:
    """Settings, run directory, resume flag and summary path from the command line."""
    defaults = TrainSettings()
    parser = argparse.ArgumentParser(prog="python -m qcsac.train", description=__doc__.splitlines()[0])
    parser.add_argument("--method", choices=METHODS, default=defaults.method)
    parser.add_argument("--ablation", choices=ABLATIONS, default=defaults.ablation)
    for name in ("qnfd", "sddu", "fer"):
        parser.add_argument(f"--{name}", action=argparse.BooleanOptionalAction, default=None)
    parser.add_argument("--seed", type=int, default=defaults.seed)
    parser.add_argument("--episodes", type=int, default=defaults.episodes)
    parser.add_argument("--num-envs", type=int, default=defaults.num_envs)
    parser.add_argument("--demos", default=None, help="demonstration dataset (default: the built-in set)")
    parser.add_argument("--device", choices=("cpu", "cuda"), default=defaults.device)
    parser.add_argument("--out", type=Path, default=None, help="run directory (default: runs/METHOD-ABLATION-SEED)")
    parser.add_argument("--resume", type=Path, default=None, help="continue the run in this directory")
    parser.add_argument("--json", type=Path, default=None, help="write the summary here")
    for f in dataclasses.fields(TrainSettings):
        if f.name in (
            "method",
            "ablation",
            "qnfd",
            "sddu",
            "fer",
            "seed",
            "episodes",
            "num_envs",
            "demos",
            "device",
            "config",
        ):
            continue
        parser.add_argument(f"--{f.name.replace('_', '-')}", type=type(getattr(defaults, f.name)), default=None)
    parser.add_argument("--config", type=json.loads, default=None, help="simulator overrides as JSON")
    args = parser.parse_args(argv)
    values = {k: v for k, v in vars(args).items() if k not in ("out", "resume", "json", "fer") and v is not None}
    if args.fer is not None:
        values["fer"] = args.fer
    try:
        settings = TrainSettings(**values)
    except ValueError as e:
        parser.error(str(e))
    if args.resume is not None:
        return settings, args.resume, True, args.json
    out = args.out or Path("runs") / f"{settings.method}-{settings.ablation}-{settings.seed}"
    return settings, out, False, args.json


def main(argv: list[str] | None = None) -> int:
    """Entry point."""
    settings, out, resume, summary_path = parse(argv)
    if resume and not (out / "checkpoint.pt").exists():
        print(f"error: --resume {out}: no checkpoint.pt there", file=sys.stderr)
        return 2
    trainer = Trainer(settings, out, resume=resume)
    print(json.dumps(trainer.settings.to_dict(), sort_keys=True), flush=True)
    try:
        summary = trainer.run(progress=sys.stderr.isatty())
    except TrainingDivergedError as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    summary["out"] = str(out)
    print(json.dumps(summary))
    if summary_path is not None:
        summary_path.write_text(json.dumps(summary, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
