"""Candidates played in one Rust batch: every env reset to its pinned scenario, each
driven by its own row of a vectorised controller, until all have ended once.

The initial state of an episode follows from its scenario alone, so an env reset to
a pinned copy of a test scenario is an exact copy of the test episode: actions that
succeed here succeed there, bit for bit.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from qcsac._memory import check_fits
from qcsac.sim import BatchSim, FirstEpisodes, Obs, Outcome

Controller = Callable[[NDArray[np.float32], int], NDArray[np.float32]]
"""(observations (N, 98), step index) -> actions (N, 2) float32."""


@dataclass
class Rollouts:
    """How each candidate's first episode went."""

    outcome: NDArray[np.int8]
    """(N,) outcome code; 0 where the horizon came first."""
    steps: NDArray[np.int32]
    """(N,) steps played until the outcome (the horizon where none)."""
    actions: NDArray[np.float32]
    """(horizon, N, 2) the actions played; rows past ``steps`` are unused."""
    x_end: NDArray[np.float64]
    """(N,) centre-of-gravity x where the episode ended [m]."""
    d_end: NDArray[np.float64]
    """(N,) cross-track error d where it ended [m]."""
    final_obs: NDArray[np.float32]
    """(N, obs_size) the observation the ending step reached (zeros where none ended)."""
    rewards: NDArray[np.float32]
    """(horizon, N) each step's reward (the simulator's float32), 0 after the episode ended."""

    @property
    def success(self) -> NDArray[np.bool_]:
        """(N,) the candidates that succeeded."""
        won: NDArray[np.bool_] = self.outcome == Outcome.SUCCESS
        return won


def play_plans(
    actions: NDArray[np.float32], plans: Sequence[NDArray[np.float32]], rows: NDArray[np.int64], t: int
) -> None:
    """Writes step ``t`` of each row's planned actions into ``actions`` (the plan's last action
    once it has run out): "replay the oracle's course, then drive a law", the first half."""
    for i in rows:
        plan = plans[i]
        actions[i] = plan[min(t, len(plan) - 1)]


def roll_out(
    pins: Sequence[dict[str, Any]],
    controller: Controller,
    horizon: int,
    config: dict[str, Any] | None = None,
    threads: int | None = None,
    *,
    benchmark: str,
) -> Rollouts:
    """Plays one episode per pin (env i reset to ``pins[i]``) for at most ``horizon`` steps,
    under version ``benchmark``'s rules."""
    n = len(pins)
    # The actions and rewards of every step are kept: (horizon, N) × 12 bytes.
    check_fits(f"{n} candidates over {horizon} steps", 12 * horizon * n)
    sim = BatchSim(n, seed=0, config=config, threads=threads, benchmark=benchmark)
    obs = sim.reset(scenarios=list(pins))
    bind = getattr(controller, "bind", None)
    if bind is not None:  # a controller that reads the batch's state (the rich adversary's)
        bind(sim)
    actions = np.zeros((horizon, n, 2), dtype=np.float32)
    state = sim.vehicle_state()
    x_end, d_end = np.array(state["x"]), obs[:, Obs.CROSS_TRACK].astype(np.float64)
    rewards = np.zeros((horizon, n), dtype=np.float32)
    played = FirstEpisodes(sim, obs, controller, horizon)
    for step in played:
        running = step.running
        actions[step.t] = step.actions
        rewards[step.t, running] = step.reward[running]
        x_end[running] = sim.vehicle_state(last_step=True)["x"][running]
        d_end[running] = step.info["final_obs"][running, Obs.CROSS_TRACK]
    # The horizon came first where the outcome is still 0: those took every step.
    return Rollouts(played.outcome, played.steps, actions, x_end, d_end, played.final_obs, rewards)


def progress_score(r: Rollouts, obstacle_end: NDArray[np.float64]) -> NDArray[np.float64]:
    """How close each failed candidate came, for ranking (higher is better; success is +inf).

    Short of the last obstacle's far face: how far it got and how far it moved out of
    its lane; past it: a bonus and the steps it then survived.
    """
    passed = r.x_end > obstacle_end
    score = np.minimum(r.x_end - obstacle_end, 0.0) + 2.0 * np.minimum(np.abs(r.d_end), 3.5)
    score = score + np.where(passed, 50.0 + 0.1 * r.steps, 0.0)
    return np.where(r.success, np.inf, score)
