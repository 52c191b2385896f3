"""Contract: the adversarial reward audit (``qcsac.oracle.adversary``) finds v2's hole and none in v3.

A cross-entropy search over a lane target and per-segment wheel offsets and speed targets,
taking over from the oracle's course once the car is past the last obstacle, maximises the
return of episodes that do not succeed. On v2 it finds a timeout that out-earns the oracle's
own success (the centre-lane weave of the scripted audit, or something like it); on v3, with
the same budget on the same scenarios, every non-success it finds earns less than success.
"""

from __future__ import annotations

import numpy as np
import pytest

from qcsac.oracle.adversary import AdversarySettings, SearchDriver, combine, oracle_returns, search
from qcsac.oracle.adversary_spaces import RichDriver, RichSpace, rich_shape
from qcsac.oracle.audit import pass_steps
from qcsac.oracle.labels import Label, find_labels, replay
from qcsac.oracle.replay import roll_out
from qcsac.sim import Outcome, default_config

SMALL = AdversarySettings(candidates=16, iterations=3)


@pytest.fixture(scope="module")
def scenarios() -> list[Label]:
    """Three avoidable test scenarios whose oracle course succeeds under both versions."""
    found = find_labels(0, 500, benchmark="v2")
    assert found is not None
    labels = [label for label in found[0].labels if label.avoidable][:6]
    outcome, _, _ = replay(labels, threads=1, benchmark="v3")
    return [label for label, o in zip(labels, outcome) if o == Outcome.SUCCESS][:3]


def test_the_search_driver_follows_the_oracle_until_it_takes_over(scenarios: list[Label]) -> None:
    label = scenarios[0]
    assert label.actions is not None
    theta = np.zeros((1, 1 + 2 * 60))
    driver = SearchDriver([label.actions], np.array([10]), theta, 10, default_config())
    obs = np.zeros((1, 98), dtype=np.float32)
    np.testing.assert_array_equal(driver(obs, 3)[0], label.actions[3])
    # Past the take-over: the law's pedal toward a 0 m/s target is the braking limit.
    assert driver(obs + np.float32(5.0) * (np.arange(98) == 1), 10)[0, 0] == pytest.approx(-0.3)


@pytest.mark.parametrize("benchmark", ["v2", "v3"])
def test_the_search_finds_v2s_hole_and_none_in_v3(scenarios: list[Label], benchmark: str) -> None:
    config = default_config()
    success = oracle_returns(scenarios, None, 1, benchmark=benchmark)
    passing = pass_steps(scenarios, config, 1, benchmark="v2")
    found = search(scenarios, success, passing, None, SMALL, 1, benchmark=benchmark)
    best = np.array([f.best_return for f in found])
    if benchmark == "v2":
        # A non-success (a timeout past the obstacles) out-earns the oracle's success.
        assert (best > success).any(), (best, success)
        assert any(f.best_outcome == "timeout" and f.best_steps == 600 for f in found)
    else:
        assert (best < success).all(), (best, success)
        assert all(f.margin > 0 for f in found)
        # Past the obstacles, the best that does not succeed ends within the grip window.
        assert all(f.best_steps <= p + 150 for f, p in zip(found, passing))


# The rich space: a lane sequence, stop-and-go past the stall rule, a stop line before the last
# obstacle, the take-over searched.


def _rich_theta(takeover: float, stop_line: float, lane: float, speed: float) -> np.ndarray:
    settings = AdversarySettings()
    segments = 600 // settings.segment_steps
    lanes = 600 // settings.lane_steps
    return np.concatenate([[takeover, stop_line, -0.3], np.full(lanes, lane), np.tile([0.0, speed], segments)])


def test_a_rich_parameter_vector_holds_a_lane_a_second_and_a_speed_and_offset_each_half_second() -> None:
    assert rich_shape(600, AdversarySettings()) == (60, 30)
    theta = _rich_theta(0.0, 0.0, 0.0, 20.0)
    assert theta.shape == (3 + 30 + 2 * 60,)
    with pytest.raises(ValueError, match="has 153 values, got 7"):
        RichDriver([np.zeros((1, 2), np.float32)], np.zeros(1, np.int64), np.zeros(1), np.zeros((1, 7)),
                   AdversarySettings(), default_config(), 600)  # fmt: skip


def test_stop_and_go_before_a_far_obstacle_outlasts_the_stall_rule_and_outearns_success() -> None:
    """Off the distribution (an obstacle 100 m ahead, beyond any stop from 70 km/h), a car that
    stops well before it and creeps, pulsing above 1 m/s before the stall time runs out, is
    never `stalled` and earns about +0.4 a step to the time limit: far more than a success
    (+44 to +112 on the test set). With no room to stop (the stop line behind the car) the
    same driver collides. This is the hole the benchmark's obstacle range keeps closed."""
    config = default_config()
    scenario = {"kick_impulse": 0.0, "obstacles": [{"distance": 100.0, "lane": 1}], "ego_lane": 1}
    far = np.full(2, 1.5 + 100.0 + 4.5)
    theta = np.stack([_rich_theta(0.0, -40.0, 0.0, 25.0), _rich_theta(0.0, 10.0, 0.0, 25.0)])
    driver = RichDriver(
        [np.zeros((1, 2), np.float32)] * 2, np.zeros(2, np.int64), far, theta, AdversarySettings(), config, 600
    )
    played = roll_out([scenario, scenario], driver, 600, config, 1, benchmark="v3")
    assert Outcome(int(played.outcome[0])) == Outcome.TIMEOUT and played.steps[0] == 600
    assert played.x_end[0] < far[0] - 20.0  # it stood well before the obstacle
    assert played.rewards[:, 0].sum() > 200.0
    assert Outcome(int(played.outcome[1])) == Outcome.COLLISION


def test_the_rich_search_finds_the_off_distribution_creep_and_nothing_on_the_test_set(scenarios: list[Label]) -> None:
    config = default_config()
    success = oracle_returns(scenarios, None, 1, benchmark="v3")
    passing = pass_steps(scenarios, config, 1, benchmark="v3")
    found = search(scenarios, success, passing, None, SMALL, 1, benchmark="v3", space=RichSpace)
    assert all(f.margin > 0 for f in found), [(f.best_return, f.success_return) for f in found]
    # The same scenarios with the obstacle moved 100 m ahead: the oracle's course is no use
    # there, so the search starts from the first step (take-over 0) and finds the creep.
    far = [
        Label(i, dict(label.scenario, obstacles=[{"distance": 100.0, "lane": 1}]), True, "bank", label.actions, None)
        for i, label in enumerate(scenarios)
    ]
    found = search(far, np.full(len(far), 100.0), np.zeros(len(far), np.int64), None, SMALL, 1, benchmark="v3",
                   space=RichSpace)  # fmt: skip
    # A timeout above the best-paid prompt success of the whole test set (the oracle's +112).
    best = max(found, key=lambda f: f.best_return)
    assert best.best_outcome == "timeout" and best.best_return > 115.0, (best.best_outcome, best.best_return)


def test_audits_combine_per_scenario_against_the_best_success_any_search_met() -> None:
    def scenario(episode: int, success: float, best: float) -> dict[str, object]:
        return {"episode": episode, "success_return": success, "best_return": best, "best_outcome": "no_grip",
                "best_steps": 200, "oracle_return": 60.0}  # fmt: skip

    a = {"benchmark": "v3", "pass": {"per_scenario": [scenario(1, 90.0, 40.0)]}}
    b = {"benchmark": "v3", "rich": {"per_scenario": [scenario(1, 70.0, 50.0), scenario(2, 60.0, 70.0)]}}
    both = combine([a, b])
    one, two = both["per_scenario"]
    assert (one["margin"], one["best_search"], one["searches"]) == (40.0, "rich", ["pass", "rich"])
    assert two["margin"] == -10.0 and not both["holds"] and both["out_earned_in"] == 1
    with pytest.raises(ValueError, match="one benchmark"):
        combine([a, {**b, "benchmark": "v2"}])
    with pytest.raises(ValueError, match="one test set"):
        combine([a, {**b, "selection": {"eval_seed": 0, "obstacle_at": 100.0}}])
