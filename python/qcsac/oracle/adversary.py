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
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from qcsac.oracle.adversary_spaces import AdversarySettings, LaneSpace, RichSpace, SearchDriver, Space
from qcsac.oracle.labels import Label, play_labels
from qcsac.oracle.replay import roll_out
from qcsac.sim import Outcome, episode_steps, full_config

__all__ = [
    "AdversarySettings",
    "Found",
    "LaneSpace",
    "SearchDriver",
    "Space",
    "audit",
    "oracle_returns",
    "search",
    "summary",
]

STARTS = ("pass", "start")
"""Where the lane space's search takes over from the oracle's course: once past the last
obstacle, or from the first step."""
SpaceMaker = Callable[[AdversarySettings, dict[str, Any], int, str], Space]
"""Makes a search space from the budget, the full config, the horizon and the benchmark."""
SEARCHES = (*STARTS, "rich")
"""The searches an audit can run: the lane space from either start, and the rich space
(:class:`~qcsac.oracle.adversary_spaces.RichSpace`), whose take-over is searched."""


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
    best_theta: NDArray[np.float64] | None = None
    """The parameters of the best non-success (for replaying it)."""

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
    space: SpaceMaker = LaneSpace,
) -> list[Found]:
    """CEM per avoidable ``labels``' scenario for the best non-success return over ``space``
    (default: :class:`LaneSpace`), the search taking over at ``takeover_steps`` (one per
    label; the oracle's success returns there are ``oracle_returns``); all candidates of all
    scenarios in one batch per iteration."""
    config = full_config(overrides)
    horizon = episode_steps(config)
    if any(label.actions is None for label in labels):
        raise ValueError("the adversarial audit needs avoidable labels (with actions)")
    s, n = len(labels), settings.candidates
    where = space(settings, config, horizon, benchmark)
    mean, std, std_floor = where.initial(labels, takeover_steps)
    elite = max(1, round(settings.elite_fraction * n))
    rng = np.random.default_rng(settings.seed)
    found = [Found(label.episode, float(r), -math.inf, "", 0, float(r)) for label, r in zip(labels, oracle_returns)]
    for _ in range(settings.iterations):
        theta = mean[:, None, :] + std[:, None, :] * rng.standard_normal((s, n, mean.shape[1]))
        theta[:, 0] = mean  # the mean itself, so a good one is never lost to noise
        flat = theta.reshape(s * n, -1)
        pins = [label.scenario for label in labels for _ in range(n)]
        r = roll_out(pins, where.driver(labels, takeover_steps, flat, n), horizon, config, threads, benchmark=benchmark)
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
                f.best_theta = theta[i, j].copy()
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
    """The adversarial audit of the avoidable ``labels`` on version ``benchmark``: per search
    of :data:`SEARCHES` in ``starts``, each scenario's best non-success return against its
    success return (the best met by any of them)."""
    from qcsac.oracle.audit import pass_steps

    config = full_config(overrides)
    success = oracle_returns(labels, overrides, threads, benchmark=benchmark)
    passing = pass_steps(labels, config, threads, benchmark=benchmark)
    # (space, take-over): the rich space searches its take-over up to the pass.
    zeros = np.zeros(len(labels), np.int64)
    plans: dict[str, tuple[SpaceMaker, NDArray[np.int64]]] = {
        "pass": (LaneSpace, passing),
        "start": (LaneSpace, zeros),
        "rich": (RichSpace, passing),
    }
    out: dict[str, Any] = {
        "benchmark": benchmark,
        "settings": settings.to_dict(),
        "episodes": [x.episode for x in labels],
    }
    found = {
        s: search(labels, success, plans[s][1], overrides, settings, threads, benchmark=benchmark, space=plans[s][0])
        for s in starts
    }
    # A margin is against the best success known in the scenario, whichever search met it.
    best = np.max([[f.success_return for f in fs] for fs in found.values()], axis=0)
    for start, fs in found.items():
        for f, b in zip(fs, best):
            f.success_return = float(b)
        out[start] = summary(fs) | {"per_scenario": [_scenario_row(f, rich=start == "rich") for f in fs]}
    return out


def _scenario_row(f: Found, *, rich: bool) -> dict[str, Any]:
    row = {
        "episode": f.episode,
        "success_return": f.success_return,
        "best_return": f.best_return,
        "best_outcome": f.best_outcome,
        "best_steps": f.best_steps,
        "oracle_return": f.oracle_return,
    }
    if rich and f.best_theta is not None:  # where the best non-success took over and stopped
        row["best_takeover_fraction"], row["best_stop_line"] = (round(float(x), 3) for x in f.best_theta[:2])
    return row


def combine(audits: list[dict[str, Any]]) -> dict[str, Any]:
    """Per scenario of any of ``audits`` (one benchmark): the best non-success any search met
    against the best success any met, with the search that found each; the margins' spread."""
    benchmarks = {a["benchmark"] for a in audits}
    if len(benchmarks) != 1:
        raise ValueError(f"audits of one benchmark can be combined, got {sorted(benchmarks)}")
    # Episode k means the same scenario only within one test set: the same evaluation seed,
    # neither moved off the distribution (an audit written before the selection was recorded
    # searched the test set of seed 0).
    sets = {(a.get("selection", {}).get("eval_seed", 0), a.get("selection", {}).get("obstacle_at")) for a in audits}
    if len(sets) != 1:
        raise ValueError(
            f"audits of one test set can be combined (evaluation seed, --obstacle-at), got {sorted(sets, key=str)}"
        )
    rows: dict[int, dict[str, Any]] = {}
    for a in audits:
        for name in SEARCHES:
            for r in a.get(name, {}).get("per_scenario", []):
                row = rows.setdefault(r["episode"], {"episode": r["episode"], "success_return": -math.inf,
                                                     "best_return": -math.inf, "searches": []})  # fmt: skip
                row["searches"].append(name)
                row["success_return"] = max(row["success_return"], r["success_return"])
                row["oracle_return"] = r["oracle_return"]
                if r["best_return"] > row["best_return"]:
                    row |= {"best_return": r["best_return"], "best_outcome": r["best_outcome"],
                            "best_steps": r["best_steps"], "best_search": name}  # fmt: skip
    per = sorted(rows.values(), key=lambda r: r["episode"])
    for r in per:
        r["margin"] = r["success_return"] - r["best_return"]
    margins = np.array([r["margin"] for r in per])
    return {
        "benchmark": benchmarks.pop(),
        "scenarios": len(per),
        "holds": bool((margins > 0).all()),
        "out_earned_in": int((margins <= 0).sum()),
        "margin": _spread(margins),
        "prompt_success_out_earned_in": int(sum(r["oracle_return"] <= r["best_return"] for r in per)),
        "smallest": sorted(per, key=lambda r: r["margin"])[:10],
        "per_scenario": per,
    }


def _main(argv: list[str] | None = None) -> int:
    import json
    from pathlib import Path

    from qcsac._cli import Parser, add_benchmark, add_eval_seed, add_threads, json_object
    from qcsac._io import write_json
    from qcsac.scoring import TEST_EPISODES

    parser = Parser(prog="python -m qcsac.oracle.adversary", description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--scenarios", type=int, default=50, help="avoidable test scenarios to search (default 50)")
    parser.add_argument(
        "--select",
        choices=SELECTIONS,
        default="first",
        help="which avoidable scenarios: the first N (default), or the N whose last obstacle is farthest "
        "(most room to stop before it)",
    )
    add_eval_seed(parser, "the labelled test set")
    parser.add_argument("--episodes", type=int, default=TEST_EPISODES, help="labelled test episodes to draw from")
    parser.add_argument("--labels", type=Path, default=None, help="oracle label file (default: cached or packaged)")
    parser.add_argument(
        "--obstacle-at",
        type=float,
        default=None,
        metavar="METRES",
        help="off the distribution: the test scenarios with one obstacle, in the car's lane, this far beyond the "
        "kick plate, labelled by the oracle here",
    )
    parser.add_argument("--config", type=json_object, default=None, help="simulator overrides as JSON")
    add_benchmark(parser)
    parser.add_argument(
        "--searches",
        "--starts",
        nargs="+",
        choices=SEARCHES,
        default=list(STARTS),
        help="the lane space taking over at the pass or the start (default both), and/or the rich space",
    )
    parser.add_argument(
        "--candidates", type=int, default=AdversarySettings.candidates, help="per scenario and iteration"
    )
    parser.add_argument("--iterations", type=int, default=AdversarySettings.iterations, help="CEM iterations")
    add_threads(parser, "simulator")
    parser.add_argument(
        "--combine",
        nargs="+",
        type=Path,
        default=None,
        metavar="AUDIT",
        help="combine audit files per scenario instead",
    )
    parser.add_argument("--json", type=Path, default=None, help="write the audit here")
    args = parser.parse_args(argv)
    if args.scenarios < 1 or args.candidates < 2 or args.iterations < 1:
        parser.error("--scenarios and --iterations must be at least 1, --candidates at least 2")
    if args.combine:
        both = combine([json.loads(path.read_text()) for path in args.combine])
        m = both["margin"]
        print(
            f"{both['benchmark']}, {both['scenarios']} scenarios combined: "
            f"{'holds' if both['holds'] else 'out-earned in ' + str(both['out_earned_in'])}; best success met minus "
            f"best non-success: min {m['min']:+.1f}, median {m['median']:+.1f}, max {m['max']:+.1f}"
        )
        if args.json is not None:
            write_json(args.json, both)
        return 0
    avoidable = _scenarios(args)
    settings = AdversarySettings(candidates=args.candidates, iterations=args.iterations)
    result = audit(avoidable, args.config, settings, tuple(args.searches), args.threads, benchmark=args.benchmark)
    result["selection"] = {"select": args.select, "obstacle_at": args.obstacle_at, "eval_seed": args.eval_seed}
    for start in args.searches:
        s, m = result[start], result[start]["margin"]
        verdict = "holds" if s["holds"] else f"out-earned in {s['out_earned_in']} of {s['scenarios']}"
        print(
            f"{args.benchmark}, search {start}: {verdict}; best success minus best non-success: "
            f"min {m['min']:+.1f}, median {m['median']:+.1f}, max {m['max']:+.1f}; the oracle's prompt success "
            f"out-earned in {s['prompt_success_out_earned_in']} of {s['scenarios']}; "
            f"best non-successes {s['best_non_success_outcomes']}"
        )
    if args.json is not None:
        write_json(args.json, result)
    return 0


SELECTIONS = ("first", "farthest")
"""Which avoidable scenarios an audit searches."""


def _scenarios(args: Any) -> list[Label]:
    """The avoidable scenarios the command line asks for."""
    from qcsac.oracle.labels import label_scenarios, labels_for, obstacle_end, stderr_progress
    from qcsac.scoring import evaluation_scenarios

    if args.obstacle_at is not None:
        if not math.isfinite(args.obstacle_at) or args.obstacle_at <= 0:
            raise ValueError(f"--obstacle-at must be a positive distance in metres, got {args.obstacle_at}")
        pins = [
            dict(s, obstacles=[{"distance": args.obstacle_at, "lane": s.get("ego_lane", 1)}])
            for s in evaluation_scenarios(args.episodes, args.eval_seed, args.config)
        ][: 2 * args.scenarios]
        labels = label_scenarios(
            pins, args.config, args.eval_seed, benchmark=args.benchmark, say=stderr_progress
        ).labels
    else:
        found = labels_for(args.labels, args.episodes, args.eval_seed, args.config, benchmark=args.benchmark)
        if found is None:
            raise ValueError(
                f"no oracle labels of evaluation seed {args.eval_seed} on benchmark {args.benchmark}: "
                f"make them with python -m qcsac.oracle --benchmark {args.benchmark}"
            )
        labels = found[0].labels
    avoidable = [label for label in labels if label.avoidable]
    if args.select == "farthest":
        far = obstacle_end([label.scenario for label in avoidable], full_config(args.config))
        avoidable = [avoidable[i] for i in np.argsort(-far, kind="stable")]
    if len(avoidable) < args.scenarios:
        raise ValueError(f"only {len(avoidable)} avoidable scenarios are labelled, --scenarios {args.scenarios}")
    return avoidable[: args.scenarios]


def main(argv: list[str] | None = None) -> int:
    """Entry point: user mistakes are one line on stderr and exit status 2."""
    from qcsac._cli import run

    return run(_main, argv, "python -m qcsac.oracle.adversary")


if __name__ == "__main__":
    import sys

    sys.exit(main())
