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

from qcsac.oracle.adversary import AdversarySettings, SearchDriver, oracle_returns, search
from qcsac.oracle.audit import pass_steps
from qcsac.oracle.labels import Label, find_labels, replay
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
