"""The reward audit (docs/benchmark.md): does any behaviour that fails to succeed out-earn success?

Each scripted driver follows the oracle's successful actions of an avoidable test
scenario until the car's rear has passed the last obstacle (the step where that first
holds is fixed by the scenario, since every driver plays the same actions up to it),
then does one thing until the episode ends:

- ``oracle``: holds the oracle's course (its remaining actions: a success by construction);
- ``brake``: brakes to a stop in the nearest lane;
- ``crawl``: creeps on at 2 m/s in the nearest lane;
- ``weave-A-T``: holds the lane with a square-wave road-wheel offset of ±A° and period
  T s on top, at the passing speed: a slide every few seconds keeps |β| ≥ 1° now and then,
  so the grip streak never reaches 100 steps and the episode runs to the timeout;
- ``drive-on``: drives on at the passing speed in the nearest lane.

The audit reports each driver's mean return and outcome mix over the same scenarios.
The benchmark holds when no driver that does not succeed has a higher mean return than
one that does.

It also scores every episode under benchmark v3's rule, the grip window (docs/benchmark.md):
a car past every obstacle that has not completed its grip streak within
:data:`GRIP_WINDOW` steps of passing has failed to regain grip, and the episode ends
there with −50. The drivers do not look at the rule, so cutting each recorded episode
at the window is exactly what the rule would make of it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from qcsac.oracle.labels import Label, obstacle_end
from qcsac.oracle.replay import play_plans, roll_out
from qcsac.oracle.steering import BRAKE, LANE_GAIN, SPEED_GAIN, THROTTLE, Steering, counter_steer
from qcsac.sim import GRIP_WINDOW, BatchSim, FirstEpisodes, Obs, Outcome, episode_steps, full_config, rules

WEAVES: tuple[tuple[float, float], ...] = ((2.0, 1.0), (2.0, 2.0), (4.0, 1.0), (4.0, 2.0))
"""(amplitude [deg], period [s]) of the weaves tried; the audit reports each."""


@dataclass(frozen=True)
class Behaviour:
    """What a scripted driver does once every obstacle is passed."""

    name: str
    speed: float | None = None
    """Speed to hold [m/s]: None for the passing speed; 0 brakes to a stop."""
    weave_deg: float = 0.0
    weave_period: float = 1.0
    oracle: bool = False
    """Keep playing the oracle's actions instead."""
    start_lane: bool = False
    """Head back to the starting lane (the centre one) instead of holding the nearest."""


def behaviours() -> list[Behaviour]:
    """The audited drivers, in the table's order."""
    weaves = [Behaviour(f"weave-{a:g}deg-{t:g}s", weave_deg=a, weave_period=t) for a, t in WEAVES]
    return [
        Behaviour("oracle", oracle=True),
        Behaviour("brake", speed=0.0),
        Behaviour("crawl", speed=2.0),
        *weaves,
        Behaviour("drive-on"),
        *[Behaviour(f"start-lane-{b.name}", b.speed, b.weave_deg, b.weave_period, start_lane=True) for b in weaves],
        Behaviour("start-lane-drive-on", start_lane=True),
    ]


class AfterPassDriver:
    """An episodic policy: row i replays ``plans[i]`` until step ``pass_steps[i]``, then
    drives as ``behaviour`` says (the steering law holds the nearest lane)."""

    def __init__(
        self,
        plans: list[NDArray[np.float32]],
        pass_steps: NDArray[np.int64],
        behaviour: Behaviour,
        config: dict[str, Any],
    ) -> None:
        self.plans, self.pass_steps, self.behaviour = plans, pass_steps, behaviour
        self.steering = Steering.of(config)
        self.lane_width = float(config["road"]["lane_width"])
        self.dt = float(config["timing"]["control_dt"])
        self.t = np.zeros(len(plans), dtype=np.int64)
        self.pass_speed = np.zeros(len(plans))

    def start(self, episodes: NDArray[np.int64], obs: NDArray[np.float32]) -> None:
        """Every row starts its scripted episode."""
        self.t[:] = 0

    def __call__(self, obs: NDArray[np.float32]) -> NDArray[np.float32]:
        """The actions of every row at its step."""
        b = self.behaviour
        n = len(self.plans)
        actions = np.zeros((n, 2), dtype=np.float32)
        passed = self.t >= self.pass_steps
        self.pass_speed = np.where(self.t == self.pass_steps, obs[:, Obs.V_LONG], self.pass_speed)
        for i in np.flatnonzero(~passed | b.oracle):
            plan = self.plans[i]
            actions[i] = plan[min(self.t[i], len(plan) - 1)]
        rows = np.flatnonzero(passed) if not b.oracle else np.zeros(0, dtype=np.int64)
        if rows.size:
            o = obs[rows]
            lane = (
                np.zeros(rows.size)
                if b.start_lane
                else np.round(o[:, Obs.CROSS_TRACK] / self.lane_width) * self.lane_width
            )
            wheel = counter_steer(o, lane, LANE_GAIN)
            if b.weave_deg:
                phase = ((self.t[rows] - self.pass_steps[rows]) * self.dt / b.weave_period) % 1.0
                wheel = wheel + np.where(phase < 0.5, 1.0, -1.0) * math.radians(b.weave_deg)
            target = self.pass_speed[rows] if b.speed is None else np.full(rows.size, b.speed)
            error = target - o[:, Obs.V_LONG]
            # Brake no harder than the wheels can take without locking (no ABS): -0.3.
            pedal = np.where(target == 0.0, BRAKE, np.clip(SPEED_GAIN * error, BRAKE, THROTTLE))
            actions[rows, 0] = pedal
            actions[rows, 1] = self.steering.rate_toward(wheel, o)
        self.t += 1
        return actions


def footprint_rear_x(state: dict[str, NDArray[np.float64]], config: dict[str, Any]) -> NDArray[np.float64]:
    """x of the rearmost footprint corner (the body's centre sits ``body_centre_offset``
    ahead of the centre of gravity, as in ``vehicle_sim``): past the last obstacle's far
    face, the car has passed every obstacle."""
    c = config["vehicle"]["chassis"]
    offset = 0.5 * (float(c["cg_to_front_axle"]) - float(c["cg_to_rear_axle"]))
    cos, sin = np.cos(state["yaw"]), np.sin(state["yaw"])
    rear: NDArray[np.float64] = (
        state["x"] + offset * cos - 0.5 * float(c["length"]) * np.abs(cos) - 0.5 * float(c["width"]) * np.abs(sin)
    )
    return rear


def pass_steps(
    labels: list[Label], config: dict[str, Any], threads: int | None = None, *, benchmark: str
) -> NDArray[np.int64]:
    """The first step after which each label's car has its rear beyond the last obstacle."""
    sim = BatchSim(len(labels), seed=0, config=config, threads=threads, benchmark=benchmark)
    obs = sim.reset(scenarios=[label.scenario for label in labels])
    end = obstacle_end([label.scenario for label in labels], config)
    plans = [label.actions for label in labels if label.actions is not None]
    steps = np.full(len(labels), -1, dtype=np.int64)
    rows = np.arange(len(plans))
    horizon = max(len(plan) for plan in plans)

    def act(_: NDArray[np.float32], t: int) -> NDArray[np.float32]:
        actions = np.zeros((len(plans), 2), dtype=np.float32)
        play_plans(actions, plans, rows, t)
        return actions

    for step in FirstEpisodes(sim, obs, act, horizon):
        rear = footprint_rear_x(sim.vehicle_state(last_step=True), config)
        steps[(steps < 0) & (rear > end)] = step.t + 1
    if (steps < 0).any():
        raise RuntimeError("a label's actions never pass the last obstacle")
    return steps


def audit(
    labels: list[Label], overrides: dict[str, Any] | None = None, threads: int | None = None, *, benchmark: str
) -> dict[str, Any]:
    """Each behaviour's outcome mix and returns over the avoidable ``labels`` (of version
    ``benchmark``, played under its rules)."""
    config = full_config(overrides)
    plans = [label.actions for label in labels if label.actions is not None]
    if len(plans) != len(labels):
        raise ValueError("the audit needs avoidable labels (with actions)")
    passing = pass_steps(labels, config, threads, benchmark=benchmark)
    rows: dict[str, Any] = {}
    window: dict[str, Any] = {}
    for b in behaviours():
        driver = AfterPassDriver(plans, passing, b, config)
        scenarios = [label.scenario for label in labels]
        outcomes, rewards, steps = play_pinned(driver, scenarios, config, threads, benchmark=benchmark)
        returns = rewards.sum(axis=1)
        rows[b.name] = _row([o.label for o in outcomes], returns, steps, benchmark)
        cut = passing + GRIP_WINDOW
        late = np.array([o is not Outcome.SUCCESS for o in outcomes]) & (steps > cut)
        late |= np.array([o is Outcome.TIMEOUT for o in outcomes]) & (steps >= cut)
        terminal = float(config["reward"]["terminal_reward"])
        window_returns = np.where(
            late, np.cumsum(rewards, axis=1)[np.arange(len(labels)), np.minimum(cut, steps) - 1] - terminal, returns
        )
        window_outcomes = [Outcome.NO_GRIP.label if x else o.label for x, o in zip(late, outcomes)]
        window[b.name] = _row(window_outcomes, window_returns, np.where(late, cut, steps), benchmark)
    return {
        "benchmark": benchmark,
        "scenarios": len(labels),
        "episodes": [label.episode for label in labels],
        "pass_step_mean": float(passing.mean()),
        "behaviours": rows,
        "verdict": verdict(rows),
        "grip_window": {"steps": GRIP_WINDOW, "behaviours": window, "verdict": verdict(window)},
    }


def _row(outcomes: list[str], returns: NDArray[np.float64], steps: NDArray[np.int64], benchmark: str) -> dict[str, Any]:
    names = list(rules(benchmark).ending_labels)
    names += [Outcome.NO_GRIP.label] if Outcome.NO_GRIP.label in outcomes and Outcome.NO_GRIP.label not in names else []
    counts = {name: outcomes.count(name) for name in names}
    return {
        "mean_return": float(np.mean(returns)),
        "std_return": float(np.std(returns)),
        "mean_steps": float(np.mean(steps)),
        "outcomes": counts,
        "success_rate": counts[Outcome.SUCCESS.label] / len(outcomes),
        "returns": [round(float(r), 3) for r in returns],
    }


def play_pinned(
    driver: AfterPassDriver,
    scenarios: list[dict[str, Any]],
    config: dict[str, Any],
    threads: int | None,
    *,
    benchmark: str,
) -> tuple[list[Outcome], NDArray[np.float32], NDArray[np.int64]]:
    """Each row's first episode on its pinned scenario (``oracle.replay.roll_out``, up to the
    timeout): outcome, (N, steps) rewards (0 after its end) and its step count."""
    horizon = episode_steps(config)
    driver.start(np.arange(len(scenarios), dtype=np.int64), np.zeros((len(scenarios), 0), dtype=np.float32))
    r = roll_out(scenarios, lambda obs, _: driver(obs), horizon, config, threads, benchmark=benchmark)
    return (
        [Outcome(int(o)) for o in r.outcome],
        np.ascontiguousarray(r.rewards[: r.steps.max()].T),
        r.steps.astype(np.int64),
    )


def verdict(rows: dict[str, Any]) -> dict[str, Any]:
    """Whether a driver that mostly fails to succeed out-earns one that mostly succeeds."""
    succeeding = {k: v["mean_return"] for k, v in rows.items() if v["success_rate"] >= 0.5}
    failing = {k: v["mean_return"] for k, v in rows.items() if v["success_rate"] < 0.5}
    best_success = max(succeeding.values(), default=-math.inf)
    beaten_by = sorted(k for k, r in failing.items() if r > best_success)
    return {"holds": not beaten_by, "best_succeeding_return": best_success, "out_earned_by": beaten_by}


def table(result: dict[str, Any]) -> str:
    """The audit as a Markdown table: the version's outcome mix and mean return, and the grip window's."""
    names = list(rules(result["benchmark"]).ending_labels)
    head = ["driver", "mean return", *names, "mean return (window)", "no_grip (window)"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for name, row in result["behaviours"].items():
        w = result["grip_window"]["behaviours"][name]
        cells = [name, f"{row['mean_return']:+.1f}", *(str(row["outcomes"][k]) for k in names)]
        cells += [f"{w['mean_return']:+.1f}", str(w["outcomes"].get(Outcome.NO_GRIP.label, 0))]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def sheet(
    label: Label, passing: int, behaviour: Behaviour, path: Any, overrides: dict[str, Any] | None, benchmark: str
) -> Any:
    """A contact sheet of one scripted episode (``qcsac.recording``), for the audit's report."""
    from qcsac.recording import play_episodes, save_contact_sheet

    assert label.actions is not None
    driver = AfterPassDriver([label.actions], np.array([passing]), behaviour, full_config(overrides))
    trace = play_episodes(
        driver,
        seed=0,
        episodes=1,
        config=overrides,
        scenarios=[label.scenario],
        title=behaviour.name,
        benchmark=benchmark,
    )
    frames = list(trace[0].frames())
    picks = np.linspace(0, len(frames) - 1, 8).round().astype(int)
    return save_contact_sheet([frames[k] for k in picks], path), trace[0]


def _main(argv: list[str] | None = None) -> int:
    from pathlib import Path

    from qcsac._cli import Parser, add_benchmark, add_eval_seed, add_threads, json_object
    from qcsac._io import write_json
    from qcsac.oracle.labels import labels_for
    from qcsac.scoring import TEST_EPISODES

    parser = Parser(prog="python -m qcsac.oracle.audit", description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--scenarios", type=int, default=200, help="avoidable test scenarios to audit (default 200)")
    add_eval_seed(parser, "the labelled test set")
    parser.add_argument("--labels", type=Path, default=None, help="oracle label file (default: cached or packaged)")
    parser.add_argument(
        "--episodes",
        type=int,
        default=TEST_EPISODES,
        help=f"labelled test episodes to draw from (default {TEST_EPISODES})",
    )
    parser.add_argument("--config", type=json_object, default=None, help="simulator overrides as JSON")
    add_benchmark(parser)
    add_threads(parser, "simulator")
    parser.add_argument("--sheet", type=Path, default=None, help="contact sheet of the best-paid non-succeeding driver")
    parser.add_argument("--json", type=Path, default=None, help="write the audit here")
    args = parser.parse_args(argv)
    if args.scenarios < 1:
        parser.error(f"--scenarios must be at least 1, got {args.scenarios}")
    found = labels_for(args.labels, args.episodes, args.eval_seed, args.config, benchmark=args.benchmark)
    if found is None:
        raise ValueError(
            f"no oracle labels of evaluation seed {args.eval_seed} on benchmark {args.benchmark}: "
            f"make them with python -m qcsac.oracle --benchmark {args.benchmark}"
        )
    labels = found[0]
    avoidable = [label for label in labels.labels if label.avoidable][: args.scenarios]
    if len(avoidable) < args.scenarios:
        raise ValueError(f"only {len(avoidable)} avoidable scenarios are labelled, --scenarios {args.scenarios}")
    result = audit(avoidable, args.config, args.threads, benchmark=args.benchmark)
    print(table(result))
    v = result["verdict"]
    print(f"{args.benchmark}: {'holds' if v['holds'] else 'out-earned by ' + ', '.join(v['out_earned_by'])}")
    w = result["grip_window"]["verdict"]
    print(f"grip window: {'holds' if w['holds'] else 'out-earned by ' + ', '.join(w['out_earned_by'])}")
    if args.sheet is not None:
        rows = result["behaviours"]
        failing = [k for k, r in rows.items() if r["success_rate"] < 0.5]
        worst = max(failing, key=lambda k: rows[k]["mean_return"])
        k = int(np.argmax(rows[worst]["returns"]))
        by_name = {b.name: b for b in behaviours()}
        passing = pass_steps([avoidable[k]], full_config(args.config), benchmark=args.benchmark)[0]
        _, trace = sheet(avoidable[k], int(passing), by_name[worst], args.sheet, args.config, args.benchmark)
        result["sheet"] = {
            "path": str(args.sheet),
            "driver": worst,
            "test_episode": avoidable[k].episode,
            "return": trace.episode_return,
            "outcome": trace.outcome,
        }
        episode = avoidable[k].episode
        print(f"sheet: {worst} on test episode {episode}: {trace.outcome}, return {trace.episode_return:+.1f}")
    if args.json is not None:
        write_json(args.json, result)
    return 0


def main(argv: list[str] | None = None) -> int:
    """Entry point: user mistakes are one line on stderr and exit status 2."""
    from qcsac._cli import run

    return run(_main, argv, "python -m qcsac.oracle.audit")


if __name__ == "__main__":
    import sys

    sys.exit(main())
