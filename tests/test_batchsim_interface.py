"""The interface (docs/benchmark.md, interfaces) of ``qcsac.sim.BatchSim``: names, shapes, dtypes, semantics."""

from __future__ import annotations

import numpy as np
import pytest

from qcsac._sim import outcome_names
from qcsac.sim import (
    BENCHMARKS,
    ENDING_LABELS,
    ENDINGS,
    OBSERVATION_SIZE,
    REWARD_TERMS,
    BatchSim,
    FirstEpisodes,
    Outcome,
    default_config,
    rules,
)


def zeros(n: int) -> np.ndarray:
    return np.zeros((n, 2), dtype=np.float32)


def test_sizes_and_defaults_come_from_rust() -> None:
    sim = BatchSim(3, seed=0)
    assert (sim.num_envs, sim.observation_size, sim.action_size) == (3, 98, 2)
    config = default_config()
    assert config == BatchSim.default_config() == sim.config()
    assert config["road"]["lanes"] == 3
    assert config["sensor"]["num_rays"] == sim.observation_size - 8
    assert sim.observation_size == OBSERVATION_SIZE


def test_outcome_codes_match_rust() -> None:
    assert [o.label for o in sorted(Outcome)] == outcome_names()
    assert (
        Outcome.RUNNING,
        Outcome.SUCCESS,
        Outcome.COLLISION,
        Outcome.OFFROAD,
        Outcome.SPIN,
        Outcome.TIMEOUT,
    ) == (
        0,
        1,
        2,
        3,
        4,
        5,
    )


def test_config_overrides_are_merged() -> None:
    sim = BatchSim(1, seed=0, config={"road": {"friction": 1.0}})
    assert sim.config()["road"]["friction"] == 1.0
    assert sim.config()["road"]["lanes"] == default_config()["road"]["lanes"]


def test_seed_none_draws_a_seed_that_reproduces() -> None:
    a, b = BatchSim(2), BatchSim(2)
    assert a.seed != b.seed
    again = BatchSim(2, seed=a.seed)
    np.testing.assert_array_equal(a.reset(seed=a.seed), again.reset(seed=a.seed))


def test_outcome_sets_are_the_simulators_endings_and_failures() -> None:
    assert ENDING_LABELS == tuple(outcome_names()[1:]) == tuple(o.label for o in ENDINGS)
    for benchmark in BENCHMARKS:
        r = rules(benchmark)
        assert tuple(o.label for o in r.failures) == r.failure_labels
        assert set(r.endings) - set(r.failures) == {Outcome.SUCCESS}
        assert Outcome.RUNNING not in r.endings and Outcome.TIMEOUT in r.failures
    # no_grip is v3's alone: a v2 score has no such column.
    assert set(rules("v3").endings) - set(rules("v2").endings) == {Outcome.NO_GRIP}
    assert set(ENDINGS) == set(rules("v3").endings)
    with pytest.raises(ValueError, match="benchmark must be one of v2, v3, got 'v4'"):
        rules("v4")
    with pytest.raises(ValueError, match="benchmark"):
        BatchSim(1, benchmark="v4")
    with pytest.raises(ValueError, match="not a setting"):
        BatchSim(1, config={"benchmark": "v2"})


def test_first_episodes_tallies_each_envs_first_episode_alone() -> None:
    """FirstEpisodes' tallies are what one-env batches of the same scenarios give, played by hand."""
    sim = BatchSim(5, seed=7, threads=1)
    obs = sim.reset(seed=7)
    pins = sim.scenarios()
    played = FirstEpisodes(sim, obs, lambda o, _: zeros(len(o))).play()
    assert not played.running.any() and played.t == played.steps.max()
    for k, pin in enumerate(pins):
        one = BatchSim(1, seed=0, threads=1)
        one.reset(scenarios=[pin])
        outcome, steps, total = 0, 0, 0.0
        while outcome == Outcome.RUNNING:
            _, reward, _, _, info = one.step(zeros(1))
            outcome, steps, total = int(info["outcome"][0]), steps + 1, total + float(reward[0])
        assert (played.outcome[k], played.steps[k], played.returns[k]) == (outcome, steps, total)
        np.testing.assert_array_equal(played.final_obs[k], info["final_obs"][0])
    cut = FirstEpisodes(sim, sim.reset(seed=7), lambda o, _: zeros(len(o)), horizon=3).play()
    assert cut.t == 3 and (cut.outcome == Outcome.RUNNING).all() and (cut.steps == 3).all()
    assert not cut.final_obs.any(), "no first episode ended within the horizon"


def test_reset_and_step_outputs() -> None:
    sim = BatchSim(4, seed=1)
    obs = sim.reset(seed=2)
    assert obs.shape == (4, 98) and obs.dtype == np.float32
    obs, reward, terminated, truncated, info = sim.step(zeros(4))
    assert obs.shape == (4, 98) and obs.dtype == np.float32
    assert reward.shape == (4,) and reward.dtype == np.float32
    assert terminated.dtype == np.bool_ and truncated.dtype == np.bool_
    assert info["outcome"].dtype == np.int8 and info["outcome"].shape == (4,)
    assert info["final_obs"].shape == (4, 98) and info["final_obs"].dtype == np.float32
    assert info["reward_terms"].shape == (4, len(REWARD_TERMS)) and info["reward_terms"].dtype == np.float32


def test_same_step_autoreset_keeps_final_obs_and_state() -> None:
    """Run to the first episode end: final_obs and vehicle_state(last_step=True) show it."""
    sim = BatchSim(1, seed=3)
    sim.reset(seed=3, scenarios=[{"kick_impulse": 1500.0}])
    for _ in range(700):
        obs, _, terminated, truncated, info = sim.step(zeros(1))
        if terminated[0] or truncated[0]:
            break
    else:
        pytest.fail("a 1500 N·s kick with no input never ended the episode")
    assert Outcome(info["outcome"][0]) != Outcome.RUNNING
    assert not np.array_equal(obs[0], info["final_obs"][0])
    fresh, ended = sim.vehicle_state(), sim.vehicle_state(last_step=True)
    assert fresh["time"][0] == 0.0 and fresh["x"][0] == 0.0
    assert ended["time"][0] > 0.0
    assert np.float32(ended["side_slip"][0]) == info["final_obs"][0][0]
    assert np.float32(ended["vx"][0]) == info["final_obs"][0][1], "vx is the body-frame v_long of the observation"
    assert sim.scenarios(last_step=True)[0]["kick_impulse"] == 1500.0
    assert sim.scenarios()[0]["kick_impulse"] == 1500.0, "the pin holds through autoreset"


def test_vehicle_state_layout() -> None:
    sim = BatchSim(5, seed=0)
    state = sim.vehicle_state()
    expected = {
        "x",
        "y",
        "yaw",
        "vx",
        "vy",
        "yaw_rate",
        "side_slip",
        "steer_wheel_angle",
        "speed",
        "time",
        "wheel_speed",
    }
    assert expected <= set(state)
    for key, value in state.items():
        assert value.dtype == np.float64
        assert value.shape == ((5, 4) if key == "wheel_speed" else (5,)), key
    one = sim.vehicle(2)
    assert one["speed"] == state["speed"][2]
    np.testing.assert_array_equal(one["wheel_speed"], state["wheel_speed"][2])


def test_scenarios_round_trip_as_pins() -> None:
    sim = BatchSim(3, seed=5)
    drawn = sim.scenarios()
    other = BatchSim(3, seed=99)
    np.testing.assert_array_equal(other.reset(scenarios=drawn), sim.reset(seed=5, scenarios=drawn))
    assert other.scenarios() == drawn


def test_pins_apply_per_env() -> None:
    pin = {"kick_impulse": 0.0, "obstacles": [], "ego_lane": 0}
    sim = BatchSim(2, seed=0)
    sim.reset(scenarios=[pin, None])
    assert sim.scenarios()[0] == pin
    assert sim.vehicle_state()["y"][0] == pytest.approx(-3.5)


def test_snapshot_restore_is_exact() -> None:
    sim = BatchSim(3, seed=7)
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, (40, 3, 2)).astype(np.float32)
    for a in actions[:10]:
        sim.step(a)
    snap = sim.snapshot()
    first = [sim.step(a)[0] for a in actions[10:]]
    sim.restore(snap)
    second = [sim.step(a)[0] for a in actions[10:]]
    np.testing.assert_array_equal(np.stack(first), np.stack(second))
    with pytest.raises(ValueError, match="snapshot"):
        BatchSim(2, seed=7).restore(snap)


def test_saved_state_resumes_exactly_in_another_batch() -> None:
    actions = np.random.default_rng(2).uniform(-1, 1, (30, 2, 2)).astype(np.float32)
    sim = BatchSim(2, seed=3)
    for a in actions[:10]:
        sim.step(a)
    text = sim.save_state()
    resumed = BatchSim(2, seed=999)
    resumed.load_state(text)
    for a in actions[10:]:
        np.testing.assert_array_equal(sim.step(a)[0], resumed.step(a)[0])
    with pytest.raises(ValueError, match="snapshot"):
        BatchSim(3, seed=3).load_state(text)
    with pytest.raises(ValueError, match="not a saved batch state"):
        resumed.load_state("{}")


def test_thread_count_does_not_change_results() -> None:
    actions = np.random.default_rng(1).uniform(-1, 1, (30, 8, 2)).astype(np.float32)
    runs = []
    for threads in (1, 2):
        sim = BatchSim(8, seed=11, threads=threads)
        assert sim.threads == threads
        runs.append(np.stack([sim.step(a)[0] for a in actions]))
    np.testing.assert_array_equal(runs[0], runs[1])


def test_scene_geometry() -> None:
    sim = BatchSim(1, seed=0)
    sim.reset(scenarios=[{"obstacles": [{"distance": 40.0, "lane": 2}]}])
    scene = sim.scene(0)
    config = sim.config()
    assert scene["car"].shape == (4, 2)
    assert scene["ray_ends"].shape == (config["sensor"]["num_rays"], 2)
    x_min, y_min, _, y_max = scene["obstacles"][0]
    assert x_min == pytest.approx(config["scenario"]["kick_plate_x"] + 40.0)
    assert (y_min + y_max) / 2 == pytest.approx(config["road"]["lane_width"])
    with pytest.raises(ValueError, match="env"):
        sim.scene(1)
