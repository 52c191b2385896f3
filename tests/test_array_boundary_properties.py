"""Property tests of the array boundary: whatever arrives, the result is a correct step
or the documented exception, and a correct step never depends on memory layout."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from qcsac.sim import BatchSim

N = 3
SIM = BatchSim(N, seed=0, threads=1)
START = SIM.snapshot()

finite_actions = hnp.arrays(np.float32, (N, 2), elements=st.floats(width=32, allow_nan=False, allow_infinity=False))
any_actions: st.SearchStrategy[np.ndarray] = hnp.arrays(
    st.sampled_from([np.float32, np.float64, np.int64, np.bool_, np.float16]),
    hnp.array_shapes(min_dims=0, max_dims=3, max_side=4),
)


def fresh() -> BatchSim:
    SIM.restore(START)
    return SIM


@given(finite_actions)
def test_finite_actions_step_and_are_clipped(actions: np.ndarray) -> None:
    obs, reward, *_ = fresh().step(actions)
    assert np.isfinite(obs).all() and np.isfinite(reward).all()
    clipped_obs = fresh().step(np.clip(actions, -1, 1))[0]
    np.testing.assert_array_equal(obs, clipped_obs)


@given(finite_actions, st.integers(0, N - 1), st.integers(0, 1), st.sampled_from([np.nan, np.inf, -np.inf]))
def test_any_non_finite_entry_is_named(actions: np.ndarray, env: int, component: int, bad: float) -> None:
    actions = actions.copy()
    actions[env, component] = bad
    first_bad = int(np.flatnonzero(~np.isfinite(actions.ravel()))[0]) // 2
    with pytest.raises(ValueError, match=f"env {first_bad} is not finite"):
        fresh().step(actions)


@given(any_actions)
def test_arbitrary_arrays_step_or_raise_documented_errors(actions: np.ndarray) -> None:
    if actions.dtype != np.float32:
        with pytest.raises(TypeError, match="float32"):
            fresh().step(actions)
    elif actions.shape != (N, 2):
        with pytest.raises(ValueError, match="shape"):
            fresh().step(actions)
    elif not np.isfinite(actions).all():
        with pytest.raises(ValueError, match="not finite"):
            fresh().step(actions)
    else:
        assert fresh().step(actions)[0].shape == (N, SIM.observation_size)


@given(finite_actions, st.sampled_from(["F", "strided", "reversed"]))
def test_memory_layout_does_not_matter(actions: np.ndarray, layout: str) -> None:
    expected = fresh().step(actions)[0]
    if layout == "F":
        view = np.asfortranarray(actions)
    elif layout == "strided":
        wide = np.zeros((N, 4), dtype=np.float32)
        wide[:, ::2] = actions
        view = wide[:, ::2]
    else:
        view = actions[::-1][::-1]
    np.testing.assert_array_equal(fresh().step(view)[0], expected)


pin = st.fixed_dictionaries(
    {},
    optional={
        "kick_impulse": st.floats(allow_nan=True, allow_infinity=True),
        "ego_lane": st.integers(-1, 4),
        "obstacles": st.lists(
            st.fixed_dictionaries({"distance": st.floats(-10, 200), "lane": st.integers(0, 4)}), max_size=3
        ),
    },
)


@given(st.lists(st.one_of(st.none(), pin), min_size=N, max_size=N))
def test_scenario_pins_apply_or_raise_value_error(pins: list[dict[str, object] | None]) -> None:
    sim = fresh()
    try:
        obs = sim.reset(scenarios=pins)
    except ValueError as e:
        message = str(e)
    else:
        message = ""
    if message:
        assert "scenario" in message, message
        return
    assert np.isfinite(obs).all()
    for p, drawn in zip(pins, sim.scenarios()):
        for key, value in (p or {}).items():
            assert drawn[key] == value
