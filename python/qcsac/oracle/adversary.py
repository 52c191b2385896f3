"""The adversarial reward audit: the best-paid episode that does not succeed, searched for.

The scripted audit (:mod:`qcsac.oracle.audit`) asks whether any of a dozen drivers out-earns
success. This one asks a search: per avoidable test scenario, the cross-entropy method
maximises the return of episodes that do *not* succeed (a success scores −∞), and the
benchmark holds where the best such return stays below the scenario's success return.

A candidate follows the oracle's successful actions until the search takes over (``pass``:
the step after which the rear is past the last obstacle; ``start``: the first step), then
drives a lane-holding, speed-holding law with the search's inputs on top: one lane target
(a cross-track offset from the starting lane [m]) and, per segment of
``segment_steps`` steps to the time limit, a road-wheel angle offset and a speed target.
Everything the scripted drivers do — weave, crawl, stop, drive on, in any lane — is one
point of that space, and so is anything between them. Searching angle and speed targets
rather than raw actions keeps neighbouring candidates' episodes close, which is what makes
the elite mean mean something (as in the oracle's own CEM).

The success return a margin is taken against is the best of the oracle's (its label
replayed) and of every success a candidate met on the way.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from qcsac.oracle.labels import Label, play_labels
from qcsac.oracle.replay import roll_out
from qcsac.oracle.steering import Steering, counter_steer
from qcsac.sim import Obs, Outcome, episode_steps, full_config

STARTS = ("pass", "start")
"""Where the search takes over from the oracle's course: once past the last obstacle, or from the first step."""
BRAKE = -0.3
"""Hardest pedal of the speed law: about threshold braking on this road (harder locks the wheels)."""
LANE_GAIN = 0.04
"""Road-wheel angle per metre of lane error of the lane-holding law [rad/m] (the scripted audit's)."""
SPEED_GAIN = 0.3
"""Pedal per m/s of speed error of the speed law."""


@dataclass(frozen=True)
class AdversarySettings:
    """The search budget per scenario and start."""

    candidates: int = 64
    """Candidates per scenario and iteration."""
    iterations: int = 12
    """Iterations."""
    elite_fraction: float = 0.125
    """Share of the candidates whose mean and spread the next iteration samples from."""
    segment_steps: int = 10
    """Control steps per segment (0.5 s: a weave of period 1 s is two segments)."""
    initial_wheel_std: float = math.radians(3.0)
    """Initial spread of the road-wheel angle offsets [rad]."""
    initial_speed_std: float = 4.0
    """Initial spread of the speed targets [m/s]."""
    initial_lane_std: float = 2.0
    """Initial spread of the lane target [m]."""
    min_wheel_std: float = math.radians(0.3)
    """Floor of the angle spread [rad]."""
    min_speed_std: float = 0.5
    """Floor of the speed spread [m/s]."""
    seed: int = 0
    """Seeds the candidates' draws."""

    def to_dict(self) -> dict[str, Any]:
        """The settings as JSON-ready values."""
        return {k: float(v) if isinstance(v, float) else v for k, v in self.__dict__.items()}


class SearchDriver:
    """Row i replays ``plans[i]`` until step ``takeover[i]``, then drives the law with ``theta[i]``:
    [lane target, then per segment a road-wheel offset and a speed target]."""

    def __init__(
        self,
        plans: list[NDArray[np.float32]],
        takeover: NDArray[np.int64],
        theta: NDArray[np.float64],
        segment_steps: int,
        config: dict[str, Any],
    ) -> None:
        self.plans, self.takeover, self.theta, self.segment_steps = plans, takeover, theta, segment_steps
        self.segments = (theta.shape[1] - 1) // 2
        self.steering = Steering.of(config)
        self.lane = float(config["road"]["lane_width"]) * (int(config["road"]["lanes"]) - 1) / 2.0

    def __call__(self, obs: NDArray[np.float32], t: int) -> NDArray[np.float32]:
        """The actions of every row at step ``t``."""
        n = len(self.plans)
        actions = np.zeros((n, 2), dtype=np.float32)
        mine = t >= self.takeover
        for i in np.flatnonzero(~mine):
            plan = self.plans[i]
            actions[i] = plan[min(t, len(plan) - 1)]
        rows = np.flatnonzero(mine)
        if rows.size:
            o, th = obs[rows], self.theta[rows]
            k = np.minimum((t - self.takeover[rows]) // self.segment_steps, self.segments - 1)
            lane = np.clip(th[:, 0], -self.lane, self.lane)
            wheel = counter_steer(o, lane, LANE_GAIN) + th[np.arange(rows.size), 1 + 2 * k]
            speed = np.maximum(th[np.arange(rows.size), 2 + 2 * k], 0.0)
            actions[rows, 0] = np.clip(SPEED_GAIN * (speed - o[:, Obs.V_LONG]), BRAKE, 0.4)
            actions[rows, 1] = self.steering.rate_toward(wheel, o)
        return actions


@dataclass
class Found:
    """What the search found in one scenario."""

    episode: int
    """The test episode."""
    success_return: float
    """The best success return known there: the oracle's, or a candidate's."""
    best_return: float
    """The best return of an episode that did not succeed (−inf if none ended otherwise)."""
    best_outcome: str
    """That episode's outcome."""
    best_steps: int
    """Its length."""
    oracle_return: float
    """The oracle's own success return there: a prompt success, the one the benchmark asks for."""

    @property
    def margin(self) -> float:
        """How far success out-earns the best non-success: > 0 where the benchmark holds."""
        return self.success_return - self.best_return

    @property
    def margin_over_oracle(self) -> float:
        """How far the oracle's prompt success out-earns the best non-success."""
        return self.oracle_return - self.best_return


def search(
    labels: list[Label],
    oracle_returns: NDArray[np.float64],
    takeover_steps: NDArray[np.int64],
    overrides: dict[str, Any] | None,
    settings: AdversarySettings,
    threads: int | None = None,
    *,
    benchmark: str,
) -> list[Found]:
    """CEM per avoidable ``labels``' scenario for the best non-success return, the search taking
    over at ``takeover_steps`` (one per label; the oracle's success returns there are
    ``oracle_returns``); all candidates of all scenarios in one batch per iteration."""
    config = full_config(overrides)
    horizon = episode_steps(config)
    plans = [label.actions for label in labels if label.actions is not None]
    if len(plans) != len(labels):
        raise ValueError("the adversarial audit needs avoidable labels (with actions)")
    s, n = len(labels), settings.candidates
    segments = max(1, math.ceil((horizon - int(takeover_steps.min())) / settings.segment_steps))
    speed0 = float(config["scenario"]["initial_speed"])
    mean = np.tile(np.concatenate([[0.0], np.tile([0.0, speed0], segments)]), (s, 1))
    std_floor = np.concatenate([[0.1], np.tile([settings.min_wheel_std, settings.min_speed_std], segments)])
    spread = np.tile([settings.initial_wheel_std, settings.initial_speed_std], segments)
    std = np.tile(np.concatenate([[settings.initial_lane_std], spread]), (s, 1))
    elite = max(1, round(settings.elite_fraction * n))
    rng = np.random.default_rng(settings.seed)
    found = [Found(label.episode, float(r), -math.inf, "", 0, float(r)) for label, r in zip(labels, oracle_returns)]
    for _ in range(settings.iterations):
        theta = mean[:, None, :] + std[:, None, :] * rng.standard_normal((s, n, mean.shape[1]))
        theta[:, 0] = mean  # the mean itself, so a good one is never lost to noise
        flat = theta.reshape(s * n, -1)
        driver = SearchDriver(
            [p for p in plans for _ in range(n)], np.repeat(takeover_steps, n), flat, settings.segment_steps, config
        )
        pins = [label.scenario for label in labels for _ in range(n)]
        r = roll_out(pins, driver, horizon, config, threads, benchmark=benchmark)
        returns = r.rewards.astype(np.float64).sum(axis=0).reshape(s, n)
        won = (r.outcome == Outcome.SUCCESS).reshape(s, n)
        fitness = np.where(won, -np.inf, returns)
        for i, f in enumerate(found):
            if won[i].any():
                f.success_return = max(f.success_return, float(returns[i][won[i]].max()))
            j = int(np.argmax(fitness[i]))
            if fitness[i, j] > f.best_return:
                row = i * n + j
                f.best_return, f.best_outcome = float(fitness[i, j]), Outcome(int(r.outcome[row])).label
                f.best_steps = int(r.steps[row])
            top = np.argsort(fitness[i])[-elite:]
            top = top[np.isfinite(fitness[i, top])]
            if top.size:
                mean[i] = theta[i, top].mean(axis=0)
                std[i] = np.maximum(theta[i, top].std(axis=0), std_floor)
    return found


def oracle_returns(
    labels: list[Label], overrides: dict[str, Any] | None, threads: int | None = None, *, benchmark: str
) -> NDArray[np.float64]:
    """Each label's return, its successful actions replayed (the search's first success return)."""
    played = play_labels(labels, overrides, threads, benchmark=benchmark)
    if not (played.outcome[: len(labels)] == Outcome.SUCCESS).all():
        raise RuntimeError(f"an oracle label does not succeed on benchmark {benchmark}: labels of another version?")
    return played.returns[: len(labels)]


def _spread(x: NDArray[np.float64]) -> dict[str, float]:
    return {
        k: float(np.percentile(x, q)) for k, q in (("min", 0), ("q25", 25), ("median", 50), ("q75", 75), ("max", 100))
    }


def summary(found: list[Found]) -> dict[str, Any]:
    """The margins' distribution and where success is out-earned: by the best success known
    there (the benchmark's verdict), and by the oracle's prompt one."""
    margins = np.array([f.margin for f in found])
    beaten = [f for f in found if f.margin <= 0]
    over_oracle = np.array([f.margin_over_oracle for f in found])
    outcomes: dict[str, int] = {}
    for f in found:
        outcomes[f.best_outcome] = outcomes.get(f.best_outcome, 0) + 1
    return {
        "scenarios": len(found),
        "holds": not beaten,
        "out_earned_in": len(beaten),
        "margin": _spread(margins),
        "prompt_success_out_earned_in": int((over_oracle <= 0).sum()),
        "margin_over_oracle": _spread(over_oracle),
        "best_non_success_outcomes": outcomes,
        "worst": [
            {
                "episode": f.episode,
                "margin": round(f.margin, 2),
                "return": round(f.best_return, 2),
                "outcome": f.best_outcome,
                "steps": f.best_steps,
                "success_return": round(f.success_return, 2),
                "oracle_return": round(f.oracle_return, 2),
            }
            for f in sorted(found, key=lambda f: f.margin)[:5]
        ],
    }


def audit(
    labels: list[Label],
    overrides: dict[str, Any] | None,
    settings: AdversarySettings,
    starts: tuple[str, ...] = STARTS,
    threads: int | None = None,
    *,
    benchmark: str,
) -> dict[str, Any]:
    """The adversarial audit of the avoidable ``labels`` on version ``benchmark``: per start,
    each scenario's best non-success return against its success return."""
    from qcsac.oracle.audit import pass_steps

    config = full_config(overrides)
    success = oracle_returns(labels, overrides, threads, benchmark=benchmark)
    takeover = {
        "pass": pass_steps(labels, config, threads, benchmark=benchmark),
        "start": np.zeros(len(labels), np.int64),
    }
    out: dict[str, Any] = {
        "benchmark": benchmark,
        "settings": settings.to_dict(),
        "episodes": [x.episode for x in labels],
    }
    found = {s: search(labels, success, takeover[s], overrides, settings, threads, benchmark=benchmark) for s in starts}
    # A margin is against the best success known in the scenario, whichever search met it.
    best = np.max([[f.success_return for f in fs] for fs in found.values()], axis=0)
    for start, fs in found.items():
        for f, b in zip(fs, best):
            f.success_return = float(b)
        out[start] = summary(fs) | {
            "per_scenario": [
                {"episode": f.episode, "success_return": f.success_return, "best_return": f.best_return,
                 "best_outcome": f.best_outcome, "best_steps": f.best_steps, "oracle_return": f.oracle_return}
                for f in fs
            ]
        }  # fmt: skip
    return out


def _main(argv: list[str] | None = None) -> int:
    from pathlib import Path

    from qcsac._cli import Parser, add_benchmark, json_object
    from qcsac._io import write_json
    from qcsac.oracle.labels import labels_for
    from qcsac.scoring import TEST_EPISODES

    parser = Parser(prog="python -m qcsac.oracle.adversary", description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--scenarios", type=int, default=50, help="avoidable test scenarios to search (default 50)")
    parser.add_argument(
        "--seed", dest="eval_seed", type=int, default=0, help="evaluation seed of the labelled test set (default 0)"
    )
    parser.add_argument("--episodes", type=int, default=TEST_EPISODES, help="labelled test episodes to draw from")
    parser.add_argument("--labels", type=Path, default=None, help="oracle label file (default: cached or packaged)")
    parser.add_argument("--config", type=json_object, default=None, help="simulator overrides as JSON")
    add_benchmark(parser)
    parser.add_argument("--starts", nargs="+", choices=STARTS, default=list(STARTS), help="where the search takes over")
    parser.add_argument(
        "--candidates", type=int, default=AdversarySettings.candidates, help="per scenario and iteration"
    )
    parser.add_argument("--iterations", type=int, default=AdversarySettings.iterations, help="CEM iterations")
    parser.add_argument("--threads", type=int, default=None, help="simulator threads (default: all cores)")
    parser.add_argument("--json", type=Path, default=None, help="write the audit here")
    args = parser.parse_args(argv)
    if args.scenarios < 1 or args.candidates < 2 or args.iterations < 1:
        parser.error("--scenarios and --iterations must be at least 1, --candidates at least 2")
    found = labels_for(args.labels, args.episodes, args.eval_seed, args.config, benchmark=args.benchmark)
    if found is None:
        raise ValueError(
            f"no oracle labels of evaluation seed {args.eval_seed} on benchmark {args.benchmark}: "
            f"make them with python -m qcsac.oracle --benchmark {args.benchmark}"
        )
    avoidable = [label for label in found[0].labels if label.avoidable][: args.scenarios]
    if len(avoidable) < args.scenarios:
        raise ValueError(f"only {len(avoidable)} avoidable scenarios are labelled, --scenarios {args.scenarios}")
    settings = AdversarySettings(candidates=args.candidates, iterations=args.iterations)
    result = audit(avoidable, args.config, settings, tuple(args.starts), args.threads, benchmark=args.benchmark)
    for start in args.starts:
        s, m = result[start], result[start]["margin"]
        verdict = "holds" if s["holds"] else f"out-earned in {s['out_earned_in']} of {s['scenarios']}"
        print(
            f"{args.benchmark}, search from {start}: {verdict}; best success minus best non-success: "
            f"min {m['min']:+.1f}, median {m['median']:+.1f}, max {m['max']:+.1f}; the oracle's prompt success "
            f"out-earned in {s['prompt_success_out_earned_in']} of {s['scenarios']}; "
            f"best non-successes {s['best_non_success_outcomes']}"
        )
    if args.json is not None:
        write_json(args.json, result)
    return 0


def main(argv: list[str] | None = None) -> int:
    """Entry point: user mistakes are one line on stderr and exit status 2."""
    from qcsac._cli import run

    return run(_main, argv, "python -m qcsac.oracle.adversary")


if __name__ == "__main__":
    import sys

    sys.exit(main())
