"""How far the kicked car needs to stop from 70 km/h, at each pedal: the physics behind the
adversarial audit's question whether a car can stand before the last obstacle.

    python tools/stopping_distance.py [--episodes 500] [--json PATH]

Every test scenario's kick (evaluation seed 0), with its obstacles removed and the grip
streak made unreachable (so that nothing but a spin or the road edge ends an episode), is
played with a constant pedal from the first step and the lane-holding counter-steer law of
the oracle; per pedal: how many cars come to rest (below 0.05 m/s), where their rearmost
footprint corner then is, and how the others ended. Beside it, the test set's farthest far
face of a last obstacle: a car that cannot stop with its rear behind that cannot stand
before the obstacles of any test scenario.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from qcsac.oracle.audit import footprint_rear_x
from qcsac.oracle.labels import obstacle_end
from qcsac.oracle.steering import LANE_GAIN, Steering, counter_steer
from qcsac.scoring import TEST_EPISODES, evaluation_scenarios
from qcsac.sim import BatchSim, Outcome, full_config

PEDALS = (-0.25, -0.3, -0.35, -0.4, -0.5, -0.7, -1.0)
REST = 0.05
"""Speed below which a car counts as at rest [m/s]."""


def stops(pedal: float, scenarios: list[dict[str, object]]) -> dict[str, object]:
    """Where each kicked car comes to rest at a constant ``pedal`` (its rear's x), or how it ended."""
    overrides = {"termination": {"grip_steps": 10**7}}
    config = full_config(overrides)
    steering = Steering.of(config)
    n = len(scenarios)
    sim = BatchSim(n, seed=0, config=overrides, threads=1, benchmark="v3")
    obs = sim.reset(scenarios=[dict(s, obstacles=[]) for s in scenarios])
    outcome = np.zeros(n, dtype=np.int8)
    rest = np.full(n, np.nan)
    for _ in range(600):
        actions = np.zeros((n, 2), dtype=np.float32)
        actions[:, 0] = pedal
        actions[:, 1] = steering.rate_toward(counter_steer(obs, np.zeros(n), LANE_GAIN), obs)
        obs, _, _, _, info = sim.step(actions)
        running = outcome == Outcome.RUNNING
        ended = running & (info["outcome"] != Outcome.RUNNING)
        outcome[ended] = info["outcome"][ended]
        state = sim.vehicle_state(last_step=True)
        now = running & ~ended & (state["speed"] < REST) & np.isnan(rest)
        rest[now] = footprint_rear_x(state, config)[now]
        if not (np.isnan(rest) & (outcome == Outcome.RUNNING)).any():
            break
    stopped = ~np.isnan(rest)
    ended_otherwise = {Outcome(int(o)).label: int((outcome[~stopped] == o).sum()) for o in set(outcome[~stopped])}
    return {
        "pedal": pedal,
        "stopped": int(stopped.sum()),
        "of": n,
        "rear_at_rest_m": None
        if not stopped.any()
        else [
            round(float(np.min(rest[stopped])), 2),
            round(float(np.median(rest[stopped])), 2),
            round(float(np.max(rest[stopped])), 2),
        ],
        "ended_otherwise": ended_otherwise,
    }


def main() -> None:
    parser = argparse.ArgumentParser(prog="tools/stopping_distance.py", description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--episodes", type=int, default=TEST_EPISODES, help="test scenarios of evaluation seed 0")
    parser.add_argument("--json", type=Path, default=None, help="write the table here")
    args = parser.parse_args()
    scenarios = evaluation_scenarios(args.episodes, 0)
    farthest = float(obstacle_end(scenarios, full_config(None)).max())
    rows = [stops(p, scenarios) for p in PEDALS]
    for r in rows:
        print(json.dumps(r))
    print(f"the test set's farthest far face of a last obstacle: {farthest:.2f} m")
    if args.json is not None:
        args.json.write_text(json.dumps({"farthest_far_face_m": round(farthest, 2), "pedals": rows}, indent=2) + "\n")


if __name__ == "__main__":
    main()
