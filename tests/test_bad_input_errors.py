"""Bad input gives the documented exception, naming what was expected, and changes nothing.

ValueError: NaN or inf actions (naming the env), wrong shapes, invalid settings or
scenario pins (naming the field), bad seeds and indices. TypeError: a wrong type or
dtype (``BatchSim.step`` takes float32 arrays only; the gymnasium envs cast any real
dtype).
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from helpers import ENV_ID
from qcsac.envs.single import OversteerAvoidanceEnv
from qcsac.sim import BatchSim


@pytest.fixture
def sim() -> BatchSim:
    return BatchSim(3, seed=0)


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
@pytest.mark.parametrize(("env", "component", "name"), [(0, 0, "pedal"), (2, 1, "steering rate")])
def test_non_finite_action_names_the_env(sim: BatchSim, bad: float, env: int, component: int, name: str) -> None:
    before = sim.snapshot()
    actions = np.zeros((3, 2), dtype=np.float32)
    actions[env, component] = bad
    with pytest.raises(ValueError, match=rf"env {env} is not finite \({name}"):
        sim.step(actions)
    reference = BatchSim(3, seed=0)
    reference.restore(before)
    np.testing.assert_array_equal(
        sim.step(np.zeros((3, 2), np.float32))[0], reference.step(np.zeros((3, 2), np.float32))[0]
    )


@pytest.mark.parametrize("shape", [(3,), (2, 2), (3, 3), (3, 2, 1), (6,), (0, 2)])
def test_wrong_shape_is_value_error(sim: BatchSim, shape: tuple[int, ...]) -> None:
    with pytest.raises(ValueError, match=r"actions must be of shape \(3, 2\)"):
        sim.step(np.zeros(shape, dtype=np.float32))


@pytest.mark.parametrize("dtype", [np.float64, np.float16, np.int32, np.bool_, ">f4"])
def test_wrong_dtype_is_type_error(sim: BatchSim, dtype: object) -> None:
    with pytest.raises(TypeError, match="float32"):
        sim.step(np.zeros((3, 2), dtype=dtype))  # type: ignore[call-overload]


@pytest.mark.parametrize("actions", [[[0.0, 0.0]] * 3, None, "actions", 1.0])
def test_not_an_array_is_type_error(sim: BatchSim, actions: object) -> None:
    with pytest.raises(TypeError, match=r"numpy\.ndarray of float32"):
        sim.step(actions)  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("config", "error", "field"),
    [
        ({"road": {"friction": -1.0}}, ValueError, "road.friction"),
        ({"road": {"lanes": 1}}, ValueError, "road.lanes"),
        ({"road": {"no_such_setting": 1}}, ValueError, "road.no_such_setting"),
        ({"road": {"friction": "wet"}}, ValueError, "road.friction"),
        ({"road": {"friction": float("nan")}}, ValueError, "road.friction"),
        ({"road": 3}, ValueError, "road"),
        ({"timing": {"physics_dt": 0.0}}, ValueError, "timing.physics_dt"),
        ({"road": {"friction": object()}}, TypeError, "road.friction"),
        ("road", TypeError, "config"),
    ],
)
def test_invalid_config(config: object, error: type[Exception], field: str) -> None:
    with pytest.raises(error, match=field.replace(".", r"\.")):
        BatchSim(1, seed=0, config=config)  # type: ignore[arg-type]


def test_config_accepts_numpy_scalars() -> None:
    sim = BatchSim(1, seed=0, config={"road": {"friction": np.float32(0.75), "lanes": np.int64(4)}})
    assert sim.config()["road"]["lanes"] == 4


@pytest.mark.parametrize(
    ("scenario", "field"),
    [
        ({"ego_lane": 7}, "ego_lane"),
        ({"obstacles": [{"distance": 30.0, "lane": 5}]}, r"obstacles\[0\]\.lane"),
        ({"obstacles": [{"distance": -1.0, "lane": 0}]}, r"obstacles\[0\]\.distance"),
        (
            {"obstacles": [{"distance": 30.0, "lane": 0}, {"distance": 40.0, "lane": 0}]},
            r"obstacles\[1\]\.lane",
        ),
        ({"kick_impulse": float("inf")}, "kick_impulse"),
        ({"kick": 1.0}, "kick"),
        ({"obstacles": [{"distance": 30.0}]}, "lane"),
    ],
)
def test_invalid_scenario_names_env_and_field(sim: BatchSim, scenario: dict[str, object], field: str) -> None:
    with pytest.raises(ValueError, match=rf"(env 1|scenarios\[1\]).*{field}"):
        sim.reset(scenarios=[None, scenario, None])


def test_scenarios_list_must_match_envs(sim: BatchSim) -> None:
    with pytest.raises(ValueError, match="scenarios has length 2, expected 3"):
        sim.reset(scenarios=[None, None])
    with pytest.raises(TypeError, match=r"scenarios\[0\] must be a dict or None"):
        sim.reset(scenarios=[1, None, None])  # type: ignore[list-item]
    with pytest.raises(TypeError, match="scenarios must be a list"):
        sim.reset(scenarios={"kick_impulse": 0.0})  # type: ignore[arg-type]


@pytest.mark.parametrize(("seed", "error"), [(-1, ValueError), (2**64, ValueError), (1.5, TypeError), ("1", TypeError)])
def test_bad_seed(seed: object, error: type[Exception]) -> None:
    with pytest.raises(error, match="seed"):
        BatchSim(1, seed=seed)  # type: ignore[arg-type]
    with pytest.raises(error, match="seed"):
        BatchSim(1, seed=0).reset(seed=seed)  # type: ignore[arg-type]


def test_bad_sizes() -> None:
    with pytest.raises(ValueError, match="num_envs"):
        BatchSim(0, seed=0)
    with pytest.raises(ValueError, match="threads"):
        BatchSim(1, seed=0, threads=0)
    with pytest.raises(ValueError, match=r"env must be an index in \[0, 1\)"):
        BatchSim(1, seed=0).vehicle(1)
    # Negative counts name their argument (Rust's unsigned ints alone would say OverflowError).
    with pytest.raises(ValueError, match="num_envs must be at least 1, got -1"):
        BatchSim(-1)
    with pytest.raises(ValueError, match="threads must be at least 1, got -2"):
        BatchSim(1, seed=0, threads=-2)
    with pytest.raises(ValueError, match="num_envs must be at least 1, got -3"):
        gym.make_vec(ENV_ID, num_envs=-3, vectorization_mode="vector_entry_point")
    assert isinstance(BatchSim(1, seed=0), BatchSim) and "road" in BatchSim.default_config()


def test_gym_env_errors() -> None:
    env = gym.make(ENV_ID)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="env 0 is not finite"):
        env.step(np.array([np.nan, 0.0], dtype=np.float32))
    with pytest.raises(ValueError, match=r"shape \(2,\)"):
        env.step(np.zeros(3, dtype=np.float32))
    with pytest.raises(TypeError, match="real-valued"):
        env.step(np.array(["a", "b"]))
    env.step(np.zeros(2, dtype=np.float64))  # any real dtype is cast
    with pytest.raises(ValueError, match="unknown reset options"):
        env.reset(options={"scenery": {}})
    with pytest.raises(ValueError, match="ego_lane"):
        env.reset(options={"scenario": {"ego_lane": 9}})
    with pytest.raises(ValueError, match=r"road\.friction"):
        gym.make(ENV_ID, config={"road": {"friction": 0.0}})
    with pytest.raises(ValueError, match="render_mode"):
        OversteerAvoidanceEnv(render_mode="ansi")


def test_vector_env_errors() -> None:
    envs = gym.make_vec(ENV_ID, num_envs=2, vectorization_mode="vector_entry_point")
    envs.reset(seed=0)
    with pytest.raises(ValueError, match="env 1 is not finite"):
        envs.step(np.array([[0.0, 0.0], [0.0, np.inf]], dtype=np.float32))
    with pytest.raises(ValueError, match=r"shape \(2, 2\)"):
        envs.step(np.zeros((3, 2), dtype=np.float32))
    with pytest.raises(ValueError, match="list of seeds"):
        envs.reset(seed=[1, 2])  # type: ignore[arg-type]


# Every value that reaches the simulator is checked once, where it enters, against its range.


@pytest.mark.parametrize("impulse", [1e30, 1e12, -1e12, 5000.5])
def test_an_out_of_range_kick_is_refused_at_reset_not_a_panic_steps_later(impulse: float) -> None:
    env = gym.make(ENV_ID)
    with pytest.raises(ValueError, match=r"`kick_impulse` must be within \[-5000, 5000\], got "):
        env.reset(options={"scenario": {"kick_impulse": impulse}})
    # The strongest valid kick runs: the car spins, every number stays finite. (A fresh env:
    # gymnasium's passive checker loses track of an env whose first reset raised.)
    env = gym.make(ENV_ID)
    env.reset(options={"scenario": {"kick_impulse": -5000.0}})
    for _ in range(100):
        obs, reward, terminated, truncated, _ = env.step(env.action_space.sample())
        assert np.isfinite(obs).all() and np.isfinite(float(reward))
        if terminated or truncated:
            break


@pytest.mark.parametrize("control_dt", [1e9, 1000.0, 0.5])
def test_a_control_step_beyond_its_range_is_refused_when_the_simulator_is_made(control_dt: float) -> None:
    """A control step of 10⁹ s used to hang the first step (10¹² physics sub-steps); one
    longer than the episode was accepted silently."""
    with pytest.raises(ValueError, match=r"`timing.control_dt`: must be within \[0.0001, 0.2\], got "):
        BatchSim(1, seed=0, config={"timing": {"control_dt": control_dt}})


def test_the_docs_list_every_valid_range() -> None:
    from pathlib import Path

    from qcsac._sim import value_ranges

    docs = (Path(__file__).parents[1] / "docs" / "benchmark.md").read_text()
    for table in value_ranges().values():
        for field, (lo, hi) in table.items():
            assert f"| `{field}` | {lo:g} … {hi:g} |" in docs, field


@pytest.mark.parametrize(
    ("scenario", "field"),
    [({"ego_lane": -1}, "ego_lane"), ({"obstacles": [{"distance": 30.0, "lane": -1}]}, r"obstacles\[0\]\.lane"),
     ({"kick_impulse": "x"}, "kick_impulse"), ({"obstacles": "abc"}, "obstacles")],
)  # fmt: skip
def test_a_pin_of_the_wrong_kind_names_its_field(sim: BatchSim, scenario: dict[str, object], field: str) -> None:
    with pytest.raises(ValueError, match=rf"env 0: `{field}` invalid"):
        sim.reset(scenarios=[scenario, None, None])


def test_a_setting_beyond_its_type_names_itself() -> None:
    with pytest.raises(ValueError, match=r"`termination\.grip_steps`: invalid value: integer `1099511627776`"):
        BatchSim(1, seed=0, config={"termination": {"grip_steps": 2**40}})
