"""How long the paper's Fig. 7a study (4 methods x 5 seeds x 3,000 episodes) would take on
this 2-core machine, from this study's QC-SAC runs and the quiet 2-run sweep benchmark.

    python results/v1-precision-width/fig7a_estimate.py

Env steps of a 3,000-episode run: a run's measured steps to episode 1,000 plus 2,000 more
episodes at its length over episodes 901-1,000 (the phase each run had reached). Rate: the
env-steps/s of one run of a 2-run sweep on the quiet machine (results/bench/
learner_precision_quiet.json, one update per env step at width 256, so the rate does not
change as episodes lengthen). QC-SAC's update is the dearest of the four methods (its
critic batch is 512 rows and QCO adds a target pass), so its cost stands for all four:
an upper bound for SAC, BC-SAC and BC.
"""

from __future__ import annotations

import csv
import json
import statistics
from pathlib import Path

HERE = Path(__file__).parent
RUNS, SEEDS, EPISODES = 4, 5, 3000


def steps_at(metrics: Path) -> dict[int, int]:
    with metrics.open(newline="") as f:
        return {int(r["episode"]): int(r["env_steps"]) for r in csv.DictReader(f)}


def main() -> None:
    machine = json.loads((HERE.parent / "bench" / "learner_precision_quiet.json").read_text())["machine"]
    per_run = {
        "fp32": statistics.mean(machine["sweep_2_runs_fp32_env_steps_per_s"]),
        "bf16": statistics.mean(machine["sweep_2_runs_bf16_env_steps_per_s"]),
    }
    projected = []
    for run in sorted((HERE / "runs").glob("*-w256-*")):
        steps = steps_at(run / "metrics.csv")
        if max(steps) < 1000:
            continue
        late = (steps[1000] - steps[900]) / 100
        projected.append(steps[1000] + (EPISODES - 1000) * late)
        print(
            f"{run.name}: {steps[1000]:,} steps to episode 1000, {late:.0f} per episode late, "
            f"{projected[-1]:,.0f} projected to {EPISODES}"
        )
    total_runs = RUNS * SEEDS
    for precision, rate in per_run.items():
        # Two runs at a time, one per core.
        hours = [
            total_runs * s / (2 * rate) / 3600 for s in (min(projected), statistics.median(projected), max(projected))
        ]
        print(
            f"{precision}: {rate:.1f} env-steps/s per run in a 2-run sweep; {total_runs} runs: "
            f"{hours[1]:.0f} h at the median run ({hours[0]:.0f}-{hours[2]:.0f} h over the runs' range)"
        )


if __name__ == "__main__":
    main()
