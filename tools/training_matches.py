"""Does this checkout train exactly as another commit does? For the experiments'
controls: a run of the commit in use, new options off, must reproduce the control
commit's ``metrics.csv`` and ``eval.jsonl`` bit for bit on the same machine.

Trains the same short run from two source trees (each a checkout with its built
extension in ``python/qcsac``), one after the other on one torch thread, and compares
every column but the wall clock.

``python tools/training_matches.py ../study-tree . --method qcsac --episodes 40``
``python tools/training_matches.py ../study-tree . --method qcsac --candidate-flags=--grad-norms``
(an option that must leave training unchanged: its own columns are reported, not compared)

The control is a commit from before benchmark versions were named (v2's, by omission);
the candidate is told ``--benchmark v2`` (``--benchmark`` changes that), since a checkout
that has versions trains on v3 unless told.
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import shlex
import subprocess
import sys
import tempfile
from pathlib import Path

WALL_CLOCK = {"wall_s"}


def train(tree: Path, out: Path, args: argparse.Namespace, extra: list[str]) -> None:
    flags = ["--method", args.method, "--seed", str(args.seed), "--episodes", str(args.episodes),
             "--hidden", "128", "--precision", "fp32", "--eval-every", str(args.eval_every),
             "--eval-episodes", "10", "--threads", "1", "--out", str(out), *extra]  # fmt: skip
    env = os.environ | {"PYTHONPATH": str(tree / "python"), "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
    subprocess.run([sys.executable, "-m", "qcsac.train", *flags], cwd=tree, env=env, check=True,
                   stdout=subprocess.DEVNULL)  # fmt: skip


def rows(path: Path) -> list[dict[str, str]]:
    with path.open(newline="") as f:
        return [{k: v for k, v in r.items() if k not in WALL_CLOCK} for r in csv.DictReader(f)]


def evals(path: Path) -> list[dict[str, object]]:
    return [
        {k: v for k, v in json.loads(line).items() if k not in WALL_CLOCK} for line in path.read_text().splitlines()
    ]


def main() -> int:
    parser = argparse.ArgumentParser(prog="tools/training_matches.py", description=__doc__.split("\n\n")[0])
    parser.add_argument("control", type=Path, help="the control commit's tree")
    parser.add_argument("candidate", type=Path, help="the tree whose training must match it")
    parser.add_argument("--method", default="qcsac")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--episodes", type=int, default=40)
    parser.add_argument("--eval-every", type=int, default=20)
    parser.add_argument(
        "--benchmark",
        choices=("v2", "v3"),
        default="v2",
        help="the candidate's --benchmark (default v2, the control's)",
    )
    parser.add_argument(
        "--candidate-flags",
        default="",
        metavar="FLAGS",
        help="more train flags for the candidate alone, e.g. --candidate-flags=--grad-norms (default: none)",
    )
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        outs = [Path(tmp) / "control", Path(tmp) / "candidate"]
        candidate = ["--benchmark", args.benchmark, *shlex.split(args.candidate_flags)]
        for tree, out, extra in zip((args.control, args.candidate), outs, ([], candidate)):
            train(tree.resolve(), out, args, extra)
        a, b = rows(outs[0] / "metrics.csv"), rows(outs[1] / "metrics.csv")
        common = sorted(set(a[0]) & set(b[0]))
        same_metrics = [{k: r[k] for k in common} for r in a] == [{k: r[k] for k in common} for r in b]
        same_evals = evals(outs[0] / "eval.jsonl") == evals(outs[1] / "eval.jsonl")
        report = {
            "method": args.method,
            "candidate_flags": args.candidate_flags,
            "episodes": args.episodes,
            "rows": [len(a), len(b)],
            "columns_compared": common,
            "columns_only_in": {"control": sorted(set(a[0]) - set(b[0])), "candidate": sorted(set(b[0]) - set(a[0]))},
            "metrics_identical": same_metrics,
            "evals_identical": same_evals,
            "updates": a[-1].get("updates"),
        }
    print(json.dumps(report))
    return 0 if same_metrics and same_evals else 1


if __name__ == "__main__":
    sys.exit(main())
