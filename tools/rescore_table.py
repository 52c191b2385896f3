"""Committed v2 policies on v3: each run's v2 score beside its re-score on another version.

Reads, in every run folder under the given roots, the score on the version it trained on
(``test-eval-s0-n500.json``, or an SB3 model's ``v2`` score of that name) and its re-score
(``v3-rescore-s0-n500.json``: ``python -m qcsac.study ROOT --rescore v3 --evaluate 500``),
and prints a Markdown table: success on each, the re-score's ``no_grip`` count, and how
the per-episode outcomes moved between the two (the same 500 test scenarios, so they pair).
An outcome that moves to anything but ``no_grip`` is not the rule's doing: it is listed.

``python tools/rescore_table.py results/study-v2/runs results/v2-pilot/runs --json out.json``
"""

from __future__ import annotations

import argparse
import collections
import json
import sys
from pathlib import Path
from typing import Any

from qcsac.run_folder import score_file_name
from qcsac.scoring import TEST_EPISODES
from qcsac.sim import Outcome

SCORE, RESCORE = score_file_name(0, TEST_EPISODES), score_file_name(0, TEST_EPISODES, "v3")


def pairs(roots: list[Path]) -> list[tuple[str, dict[str, Any], dict[str, Any]]]:
    """(run, its own score, its re-score) for every run folder under ``roots`` that has both."""
    out = []
    for root in roots:
        for run in sorted(p for p in root.iterdir() if p.is_dir()):
            if (run / SCORE).is_file() and (run / RESCORE).is_file():
                own, again = json.loads((run / SCORE).read_text()), json.loads((run / RESCORE).read_text())
                if own.get("policy_sha256") != again.get("policy_sha256"):
                    raise ValueError(f"{run}: its score and re-score are of different weights")
                out.append((str(run), own, again))
    return out


def main() -> int:
    parser = argparse.ArgumentParser(prog="tools/rescore_table.py", description=__doc__.split("\n\n")[0])
    parser.add_argument("roots", type=Path, nargs="+", help="folders of run folders")
    parser.add_argument("--json", type=Path, help="write the rows here")
    args = parser.parse_args()
    rows: list[dict[str, Any]] = []
    moved: collections.Counter[str] = collections.Counter()
    other: list[dict[str, Any]] = []
    print("| run | v2 success | v3 success | v3 no_grip | v3 among avoidable | outcomes moved |")
    print("|---|---|---|---|---|---|")
    for run, own, again in pairs(args.roots):
        changes = collections.Counter(
            f"{a}→{b}" for a, b in zip(own["episode_outcomes"], again["episode_outcomes"]) if a != b
        )
        moved.update(changes)
        for k, (a, b) in enumerate(zip(own["episode_outcomes"], again["episode_outcomes"])):
            if a != b and b != Outcome.NO_GRIP.label:
                other.append({"run": run, "test_episode": k, "own": a, "rescore": b})
        among = again.get("oracle", {}).get("success_among_avoidable")
        among_text = "–" if among is None else f"{100 * among:.1f}%"
        row = {
            "run": run,
            "own": own["benchmark"],
            "rescore": again["benchmark"],
            "own_success": own["success_rate"],
            "rescore_success": again["success_rate"],
            Outcome.NO_GRIP.label: again["outcomes"].get(Outcome.NO_GRIP.label, 0),
            "rescore_among_avoidable": among,
            "moved": dict(changes),
        }
        rows.append(row)
        print(
            f"| {run.removeprefix('results/')} | {100 * own['success_rate']:.1f}% | "
            f"{100 * again['success_rate']:.1f}% | {row['no_grip']} | {among_text} | "
            + (", ".join(f"{k} {v}" for k, v in sorted(changes.items())) or "none")
            + " |"
        )
    print(f"\nall runs: {dict(moved)}; moved to anything but no_grip: {other}")
    if args.json is not None:
        args.json.write_text(json.dumps({"rows": rows, "moved": dict(moved), "not_the_rule": other}, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
