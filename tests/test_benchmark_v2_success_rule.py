"""Contract: benchmark v2's success rule, on the oracle's real solutions.

- an oracle solution followed by full braking to rest ends in success, not timeout;
- the same scenarios with the car brought to rest before the last obstacle end stalled;
- over random drivers, no episode ends in timeout (or runs on) once every obstacle is
  passed with the last 100 steps after the kick in grip: an independent Python reading
  of the rule, from the observations and the car's position, against the simulator's.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import pytest
from numpy.typing import NDArray

from qcsac.oracle.audit import footprint_rear_x, pass_steps
from qcsac.oracle.labels import Label, find_labels, obstacle_end
from qcsac.sim import BENCHMARKS, BatchSim, Outcome, default_config

CONFIG = default_config()
GRIP = CONFIG["termination"]["grip_side_slip"]
STREAK = CONFIG["termination"]["grip_steps"]


@pytest.fixture(scope="module")
def avoidable() -> list[Label]:
    """The avoidable scenarios of the default test set, from the packaged labels."""
    found = find_labels(0, 500, benchmark="v2")
    assert found is not None, "the default test set's labels ship with the package"
    return [label for label in found[0].labels if label.avoidable]


@pytest.fixture(scope="module")
def solved(avoidable: list[Label]) -> list[Label]:
    """The first 24 of them."""
    return avoidable[:24]


def _rear_x(sim: BatchSim) -> NDArray[np.float64]:
    return footprint_rear_x(sim.vehicle_state(last_step=True), CONFIG)


def _play(
    labels: list[Label],
    switch: Callable[[int, NDArray[np.float32]], NDArray[np.bool_]],
    after: NDArray[np.float32],
    keep_steering: bool = False,
) -> dict[str, NDArray[Any]]:
    """Row i plays label i's actions until ``switch(t, obs)`` first holds for it, then
    ``after[i]`` to the end (with ``keep_steering``, only ``after``'s pedal: the label's
    steering rates go on); returns each first episode's outcome, speed and rear x at its end."""
    n = len(labels)
    sim = BatchSim(n, seed=0, threads=1, benchmark="v2")
    obs = sim.reset(scenarios=[label.scenario for label in labels])
    outcome = np.zeros(n, dtype=np.int8)
    switched = np.zeros(n, dtype=bool)
    speed = np.zeros(n)
    rear = np.zeros(n)
    t = 0
    while (outcome == 0).any():
        switched |= switch(t, obs)
        plan = np.array([la.actions[min(t, len(la.actions) - 1)] for la in labels if la.actions is not None])
        actions = np.where(switched[:, None], after, plan).astype(np.float32)
        if keep_steering:
            actions[:, 1] = plan[:, 1]
        obs, _, _, _, info = sim.step(actions)
        t += 1
        ended = (info["outcome"] != 0) & (outcome == 0)
        s = sim.vehicle_state(last_step=True)
        speed[ended] = np.hypot(s["vx"], s["vy"])[ended]
        rear[ended] = _rear_x(sim)[ended]
        outcome[ended] = info["outcome"][ended]
    return {"outcome": outcome, "speed": speed, "rear": rear}


def test_v2_runs_beside_v3() -> None:
    assert BENCHMARKS == ("v2", "v3")
    assert BatchSim(1, seed=0, benchmark="v2").benchmark == "v2"


def test_an_oracle_solution_then_full_braking_to_rest_succeeds(solved: list[Label]) -> None:
    # The oracle drives until every obstacle is passed and the car runs straight again
    # (full braking locks the wheels, which then cannot steer: no ABS), then brakes fully
    # with the steering wheel held until the car stands.
    passing = pass_steps(solved, CONFIG, threads=1, benchmark="v2")

    def settled(t: int, obs: NDArray[np.float32]) -> NDArray[np.bool_]:
        straight: NDArray[np.bool_] = (np.abs(obs[:, 5]) < np.radians(0.5)) & (np.abs(obs[:, 6]) < np.radians(1.0))
        return (t >= passing) & straight

    brake = np.tile(np.array([-1.0, 0.0], dtype=np.float32), (len(solved), 1))
    r = _play(solved, settled, brake)
    assert (r["outcome"] != Outcome.TIMEOUT).all()
    assert (r["outcome"] == Outcome.SUCCESS).all(), r["outcome"]
    # Some of them stood still before their streak was complete: a success at rest.
    assert (r["speed"] == 0.0).any(), r["speed"]


def test_the_same_scenarios_brought_to_rest_before_the_last_obstacle_stall(avoidable: list[Label]) -> None:
    # Braking at −0.5 from the 6th step, the oracle's steering kept: some cars stop before
    # their last obstacle (the rest collide, spin or leave the road: v1's geometry puts
    # the obstacles nearer than a stop), and each of those has stalled, never timed out.
    end = obstacle_end([label.scenario for label in avoidable], CONFIG)
    brake = np.tile(np.array([-0.5, 0.0], dtype=np.float32), (len(avoidable), 1))
    r = _play(avoidable, lambda t, _: np.full(len(avoidable), t >= 5), brake, keep_steering=True)
    assert (r["outcome"] != Outcome.TIMEOUT).all()
    before = (r["speed"] == 0.0) & (r["rear"] <= end)
    assert before.sum() >= 10, before.sum()
    assert (r["outcome"][before] == Outcome.STALLED).all()
    stalled = r["outcome"] == Outcome.STALLED
    assert (r["rear"][stalled] <= end[stalled]).all()


@pytest.mark.parametrize(("seed", "benchmark"), [(0, "v2"), (1, "v2"), (0, "v3")])
def test_no_episode_runs_on_past_every_obstacle_with_100_grip_steps(
    solved: list[Label], seed: int, benchmark: str
) -> None:
    # Oracle solutions up to a random step, then random drivers (smooth random pedal and
    # steering rate, some gentle, some wild) until the 30 s limit; plus plain uniform noise.
    # v3 keeps v2's success rule (its grip window only ends episodes that have not succeeded).
    rng = np.random.default_rng(seed)
    n = len(solved)
    switch = rng.integers(0, 120, size=n)
    scale = rng.choice([0.05, 0.2, 1.0], size=(n, 1))
    bias = rng.uniform(-0.5, 0.3, size=(n, 1))
    sim = BatchSim(n, seed=0, threads=1, benchmark=benchmark)
    sim.reset(scenarios=[label.scenario for label in solved])
    end = obstacle_end([label.scenario for label in solved], CONFIG)
    streak = np.zeros(n, dtype=np.int64)
    kicked = np.zeros(n, dtype=bool)
    outcome = np.zeros(n, dtype=np.int8)
    noise = np.zeros((n, 2))
    checked = 0
    for t in range(600):
        noise = 0.9 * noise + 0.1 * rng.uniform(-1, 1, size=(n, 2))
        plan = np.array([la.actions[min(t, len(la.actions) - 1)] for la in solved if la.actions is not None])
        mine = np.clip(np.column_stack([bias[:, 0], np.zeros(n)]) + scale * noise * 4.0, -1, 1)
        actions = np.where((t >= switch)[:, None], mine, plan).astype(np.float32)
        _, _, _, _, info = sim.step(actions)
        running = outcome == 0
        obs = info["final_obs"]
        # The kick comes once the rear axle crosses the plate, in the 4th step (0.15 s).
        kicked |= t + 1 >= 4
        streak = np.where(kicked & (np.abs(obs[:, 0]) < GRIP), streak + 1, 0)
        due = running & (streak >= STREAK + 1) & (_rear_x(sim) > end)
        # The rule's earlier outcomes may come first; running on or timing out may not.
        assert not (due & (info["outcome"] == Outcome.RUNNING)).any(), t
        assert not (due & (info["outcome"] == Outcome.TIMEOUT)).any(), t
        checked += int((running & (info["outcome"] == Outcome.SUCCESS)).sum())
        ended = running & (info["outcome"] != 0)
        outcome[ended] = info["outcome"][ended]
        if not (outcome == 0).any():
            break
    assert checked > 0, "some random driver succeeded, so the rule was exercised"
