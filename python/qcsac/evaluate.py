"""``python -m qcsac.evaluate CHECKPOINT --episodes 500 --seed S``: the paper's Table I row.

Deterministic (mean) actions on random test scenarios whose seeds are disjoint from
training's; prints success rate, successes and failures, and each failure outcome.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from qcsac.learn.evaluation import evaluate
from qcsac.policy import load_policy


def main(argv: list[str] | None = None) -> int:
    """Entry point."""
    parser = argparse.ArgumentParser(prog="python -m qcsac.evaluate", description=__doc__.splitlines()[0])
    parser.add_argument("checkpoint", type=Path, help="run directory, policy.pt or checkpoint.pt")
    parser.add_argument("--episodes", type=int, default=500)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--config", type=json.loads, default=None, help="simulator overrides as JSON")
    parser.add_argument("--json", type=Path, default=None, help="write the summary here")
    args = parser.parse_args(argv)
    try:
        policy = load_policy(args.checkpoint)
    except (FileNotFoundError, ValueError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    summary = evaluate(policy, args.episodes, args.seed, args.config)
    o = summary["outcomes"]
    print(f"| {'method':<24} | success rate | success | fail | collision | offroad | spin | timeout |")
    print(
        f"| {args.checkpoint!s:<24} | {100 * summary['success_rate']:>11.1f}% | {summary['success']:>7} | "
        f"{summary['fail']:>4} | {o['collision']:>9} | {o['offroad']:>7} | {o['spin']:>4} | {o['timeout']:>7} |"
    )
    if args.json is not None:
        args.json.write_text(json.dumps(summary, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
