"""The cross-entropy method over piecewise-constant road-wheel-angle targets and pedal,
for the scenarios the manoeuvre bank did not solve.

A candidate holds a road-wheel angle target and a pedal for each of ``segments``
segments of ``segment_steps`` control steps (default 12 × 0.25 s: the slide and the
swerve), then hands over to the counter-steer law holding the nearest lane, which
catches what is left of the slide and drives on. Searching targets rather than raw
steering rates keeps neighbouring candidates' trajectories close, which is what makes
the elite mean mean something. Every candidate of every open scenario runs in one
batch per iteration; a scenario leaves the search at its first success.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from qcsac.oracle.replay import Controller, Rollouts, progress_score, roll_out
from qcsac.oracle.steering import LANE_GAIN, Steering, counter_steer
from qcsac.sim import Obs


@dataclass(frozen=True)
class CemSettings:
    """The search budget. A scenario not solved within it is labelled ``not found``."""

    candidates: int = 128
    """Candidates per scenario and iteration."""
    elite_fraction: float = 0.1
    """Share of the candidates whose mean and spread the next iteration samples from."""
    iterations: int = 16
    """Most iterations per scenario."""
    segments: int = 12
    """Piecewise-constant segments before the hand-over to the lane-keeping law."""
    segment_steps: int = 5
    """Control steps per segment (0.25 s)."""
    initial_angle_std: float = np.radians(4.0)
    """Initial spread of the road-wheel angle targets [rad]."""
    initial_pedal_std: float = 0.3
    """Initial spread of the pedal."""
    min_angle_std: float = np.radians(0.5)
    """Floor of the angle spread, so the search never collapses onto a failing mean [rad]."""
    min_pedal_std: float = 0.05
    """Floor of the pedal spread."""
    horizon: int = 200
    """Steps a candidate may take (10 s); one without success by then failed."""
    seed: int = 0
    """Seeds the candidates' draws."""

    def to_dict(self) -> dict[str, Any]:
        """The settings as JSON-ready values (part of the label cache's key)."""
        return {k: float(v) if isinstance(v, float | np.floating) else v for k, v in self.__dict__.items()}


def initial_mean(actions: NDArray[np.float32], settings: CemSettings, config: dict[str, Any]) -> NDArray[np.float64]:
    """Segment means of a played action sequence (T, 2): where the search starts.

    The road-wheel angle is the steering wheel's, integrated from the rate actions
    (ignoring the end stops, which a sequence worth starting from does not reach).
    """
    steering = Steering.of(config)
    dt = float(config["timing"]["control_dt"])
    n = settings.segments * settings.segment_steps
    padded = np.zeros((n, 2))
    k = min(n, len(actions))
    padded[:k] = actions[:k]
    wheel = np.cumsum(padded[:, 1] * steering.max_rate * dt) / steering.ratio
    per = settings.segment_steps
    angle = wheel.reshape(settings.segments, per).mean(axis=1)
    pedal = padded[:, 0].reshape(settings.segments, per).mean(axis=1)
    return np.concatenate([angle, pedal])


def segment_controller(theta: NDArray[np.float64], settings: CemSettings, config: dict[str, Any]) -> Controller:
    """Row i plays the targets ``theta[i]`` = [angles (segments), pedals (segments)], then holds its lane."""
    steering = Steering.of(config)
    lane_width = float(config["road"]["lane_width"])
    m = settings.segments
    angles, pedals = theta[:, :m], np.clip(theta[:, m:], -1.0, 1.0)

    def act(obs: NDArray[np.float32], t: int) -> NDArray[np.float32]:
        segment = t // settings.segment_steps
        if segment < m:
            road_wheel, pedal = angles[:, segment], pedals[:, segment]
        else:
            lane = np.round(obs[:, Obs.CROSS_TRACK] / lane_width) * lane_width
            road_wheel, pedal = counter_steer(obs, lane, LANE_GAIN), np.zeros(len(obs))
        return np.stack([pedal, steering.rate_toward(road_wheel, obs)], axis=1).astype(np.float32)

    return act


@dataclass
class CemResult:
    """The search's outcome for one scenario."""

    actions: NDArray[np.float32] | None
    """The successful action sequence (steps, 2), or None if none was found."""
    iterations: int
    """Iterations run."""
    candidates: int
    """Candidates played."""


def search(
    scenarios: list[dict[str, Any]],
    start: list[NDArray[np.float64]],
    obstacle_end: NDArray[np.float64],
    config: dict[str, Any],
    settings: CemSettings,
    threads: int | None = None,
    progress: Callable[[int, int], None] | None = None,
    *,
    benchmark: str,
) -> list[CemResult]:
    """CEM for each scenario from its start mean; all open scenarios share one batch per iteration."""
    rng = np.random.default_rng(settings.seed)
    n, m, k = settings.candidates, settings.segments, max(1, round(settings.elite_fraction * settings.candidates))
    mean = np.array(start, dtype=np.float64).reshape(len(scenarios), 2 * m)
    std_floor = np.concatenate([np.full(m, settings.min_angle_std), np.full(m, settings.min_pedal_std)])
    std = np.tile(
        np.concatenate([np.full(m, settings.initial_angle_std), np.full(m, settings.initial_pedal_std)]),
        (len(scenarios), 1),
    )
    results = [CemResult(None, 0, 0) for _ in scenarios]
    open_ = list(range(len(scenarios)))
    for iteration in range(settings.iterations):
        if not open_:
            break
        theta = mean[open_, None, :] + std[open_, None, :] * rng.standard_normal((len(open_), n, 2 * m))
        # The first candidate replays the mean itself, so a good start is never lost to noise.
        theta[:, 0] = mean[open_]
        pins = [scenarios[i] for i in open_ for _ in range(n)]
        r: Rollouts = roll_out(
            pins,
            segment_controller(theta.reshape(-1, 2 * m), settings, config),
            settings.horizon,
            config,
            threads,
            benchmark=benchmark,
        )
        score = progress_score(r, np.repeat(obstacle_end[open_], n)).reshape(len(open_), n)
        still_open = []
        for row, i in enumerate(open_):
            res = results[i]
            res.iterations, res.candidates = iteration + 1, res.candidates + n
            winners = np.flatnonzero(np.isinf(score[row]))
            if winners.size:
                j = row * n + int(winners[0])
                res.actions = r.actions[: r.steps[j], j].copy()
                continue
            elite = np.argsort(score[row])[-k:]
            mean[i] = theta[row, elite].mean(axis=0)
            std[i] = np.maximum(theta[row, elite].std(axis=0), std_floor)
            still_open.append(i)
        open_ = still_open
        if progress is not None:
            progress(iteration + 1, len(open_))
    return results
