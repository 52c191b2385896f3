"""The demonstrator: determinism for a seed, independence from batch size, documented
settings, and a competent driver when every imperfection is off."""

from __future__ import annotations

import ast
import dataclasses
import inspect
import math

import numpy as np
import pytest

from qcsac.demos import DemonstratorSettings, generate
from qcsac.demos import settings as settings_module
from qcsac.demos.demonstrator import Demonstrator, draw_episode
from qcsac.demos.generate import episode_rng
from qcsac.sim import BatchSim


def test_same_seed_same_data() -> None:
    a, b = generate(6, seed=11), generate(6, seed=11)
    for name in ("observations", "actions", "rewards", "episode_lengths", "episode_outcomes"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    assert a.settings == b.settings
    c = generate(6, seed=12)
    assert not np.array_equal(a.episode_lengths, c.episode_lengths) or not np.array_equal(a.actions, c.actions)


def test_data_does_not_depend_on_batch_size_or_threads() -> None:
    whole = generate(7, seed=5, num_envs=7, threads=2)
    waves = generate(7, seed=5, num_envs=3, threads=1)
    for name in ("observations", "actions", "rewards", "next_observations", "episode_outcomes"):
        np.testing.assert_array_equal(getattr(whole, name), getattr(waves, name), err_msg=name)
    # Episode e is the first episode env e of BatchSim(episodes, seed) would draw.
    first = BatchSim(7, seed=5, threads=1).reset(seed=5)
    np.testing.assert_array_equal(whole.observations[whole.episode_starts], first)


def test_settings_are_recorded_whole() -> None:
    data = generate(2, seed=1, config={"road": {"friction": 0.6}})
    settings = data.settings
    assert settings["source"] == "demonstrator" and settings["seed"] == 1
    assert DemonstratorSettings.from_dict(settings["demonstrator"]) == DemonstratorSettings()
    assert settings["config_overrides"] == {"road": {"friction": 0.6}}
    assert settings["config"]["road"]["friction"] == 0.6
    assert {"qcsac", "numpy"} <= set(settings["versions"])


def test_actions_are_valid() -> None:
    data = generate(4, seed=2)
    assert data.actions.dtype == np.float32 and np.abs(data.actions).max() <= 1.0


def test_every_setting_has_a_docstring() -> None:
    tree = ast.parse(inspect.getsource(settings_module))
    cls = next(n for n in tree.body if isinstance(n, ast.ClassDef) and n.name == "DemonstratorSettings")
    documented = set()
    for field_node, after in zip(cls.body, cls.body[1:]):
        if (
            isinstance(field_node, ast.AnnAssign)
            and isinstance(after, ast.Expr)
            and isinstance(after.value, ast.Constant)
        ):
            documented.add(field_node.target.id)  # type: ignore[union-attr]
    assert documented == {f.name for f in dataclasses.fields(DemonstratorSettings)}


def test_competent_switches_every_imperfection_off() -> None:
    human, competent = DemonstratorSettings(), DemonstratorSettings().competent()
    changed = {f.name for f in dataclasses.fields(human) if getattr(human, f.name) != getattr(competent, f.name)}
    assert changed == {
        "perception_delay_steps",
        "reaction_delay_steps",
        "gain_bias",
        "gain_spread",
        "steer_lag",
        "steer_noise",
        "wrong_way_probability",
        "panic_brake_probability",
        "caution_probability",
        "notice_time",
        "wrong_lane_probability",
        "fixation_probability",
        "swerve_gain",
        "lane_misjudge_probability",
    }
    draw = draw_episode(competent, episode_rng(0, 0), 10)
    assert (draw.perception_delay, draw.reaction_delay, draw.gain) == (0, 0, 1.0)
    assert not (draw.wrong_way or draw.panic or draw.wrong_lane or draw.fixated or draw.lane_shift)


def test_competent_driver_succeeds_far_more_often_than_the_default() -> None:
    # On benchmark v1 the competent driver succeeds in 57.7% of 1,000 episodes (seed 0;
    # docs/demonstrations.md), the default in 10-17%: the imperfections are what fails.
    competent = generate(40, seed=3, settings=DemonstratorSettings().competent())
    default = generate(40, seed=3)
    assert competent.success_rate >= 0.5, competent.summary()
    assert competent.success_rate >= default.success_rate + 0.3, (competent.summary(), default.summary())


def test_raising_one_probability_keeps_the_other_draws() -> None:
    base = DemonstratorSettings()
    more_panic = dataclasses.replace(base, panic_brake_probability=0.9)
    a, b = draw_episode(base, episode_rng(4, 2), 20), draw_episode(more_panic, episode_rng(4, 2), 20)
    assert (a.reaction_delay, a.gain, a.notice_time, a.lane_shift) == (
        b.reaction_delay,
        b.gain,
        b.notice_time,
        b.lane_shift,
    )
    np.testing.assert_array_equal(a.noise, b.noise)


@pytest.mark.parametrize(
    "change",
    [
        {"reaction_delay_steps": (3, 1)},
        {"panic_brake_probability": 1.5},
        {"steer_lag": -0.1},
        {"notice_time": (-1.0, 2.0)},
        {"max_steer_rate": 0.0},
        {"swerve_gain": 0.0},
    ],
)
def test_bad_settings_are_refused(change: dict[str, object]) -> None:
    with pytest.raises(ValueError, match=next(iter(change))):
        dataclasses.replace(DemonstratorSettings(), **change)  # type: ignore[arg-type]


def test_settings_round_trip_through_json_values() -> None:
    settings = dataclasses.replace(DemonstratorSettings(), notice_time=(1.0, 2.0))
    assert DemonstratorSettings.from_dict(settings.to_dict()) == settings
    with pytest.raises(ValueError, match="unknown demonstrator settings"):
        DemonstratorSettings.from_dict({"no_such_setting": 1})


def test_driver_reads_obstacles_from_the_rays() -> None:
    """With an obstacle pinned in its lane, a competent driver leaves the lane and passes it."""
    sim = BatchSim(1, seed=0, threads=1)
    obs = sim.reset(scenarios=[{"kick_impulse": 0.0, "obstacles": [{"distance": 40.0, "lane": 1}]}])
    driver = Demonstrator(DemonstratorSettings().competent(), sim.config(), 1)
    driver.start(np.arange(1), obs, [draw_episode(driver.settings, episode_rng(0, 0), driver.max_steps)])
    lateral = []
    for _ in range(driver.max_steps):
        obs, _, terminated, truncated, info = sim.step(driver.act(obs))
        lateral.append(float(info["final_obs"][0, 4]))
        if terminated[0] or truncated[0]:
            break
    assert int(info["outcome"][0]) == 1, info["outcome"]
    assert max(abs(y) for y in lateral) > 0.5 * sim.config()["road"]["lane_width"]
    assert math.isfinite(sum(lateral))
