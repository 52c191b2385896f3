"""``qcsac.study ROOT --report DIR``: the paper's Table I and Fig. 7a–c from a folder of runs.

Runs are named by configuration (the paper's: QC-SAC and its ablations, SAC, BC-SAC and
BC with and without QNfD and SDDU) and must agree in every other setting but the seed.
The report is deterministic: the same folders give the same bytes (seeded bootstrap,
no timestamps in the PNGs).

- ``table1.md``: per configuration, the paper's figure beside ours: test success per
  seed, its mean, the IQM with rliable's stratified-bootstrap 95% interval over runs
  (three runs or more), success among the oracle's avoidable scenarios, each failure
  outcome split avoidable / not found (mean per run), episodes, env steps, hours; below
  it, rliable's probability of improvement for each of the paper's claimed orderings
  (three runs or more each); the paired test over the shared test scenarios for each of
  those orderings (`stats.paired_over_scenarios`: it has the power of 500 pairs that
  3–5 runs a side lack, and leaves out the seed-to-seed variance that the intervals
  over runs carry); the held-out success slope over episodes 2,000–3,000 per
  configuration (the paper's "declines after about 2,000 episodes"); the test scenarios
  each configuration's seeds solve together, and the successes in scenarios the oracle
  found no way through (a check of the oracle: none, if it is right).
- ``fig7a.png`` (the four methods), ``fig7b.png`` (the baselines with QNfD and SDDU),
  ``fig7c.png`` (QC-SAC's ablations), each with four panels: training return against
  episode (a moving mean, then mean ± std over seeds, as the paper; seeds faint),
  held-out success against episode, rliable's interval estimates of the final test
  scores, and SDDU's demonstration-set size.
- ``report.json``: every number in the table.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from qcsac._io import write_atomic, write_json
from qcsac.extras import require
from qcsac.sim import Outcome, rules
from qcsac.study import contrasts
from qcsac.study.records import RunRecord
from qcsac.study.stats import (
    MIN_RUNS,
    improvement_probability,
    interval_estimates,
    iqm_interval,
    mean_interval,
    paired_over_scenarios,
    slope,
)

SMOOTHING = 50
"""Episodes in the moving mean of a run's training return before the mean over seeds."""
FIGURES: dict[str, tuple[str, tuple[str, ...]]] = {
    "7a": ("Fig. 7a: the four methods", ("QC-SAC", "BC-SAC", "SAC", "BC")),
    "7b": (
        "Fig. 7b: QNfD and SDDU on the baselines",
        ("SAC", "SAC + QNfD + SDDU", "BC-SAC", "BC-SAC + QNfD + SDDU", "BC", "BC + SDDU"),
    ),
    "7c": (
        "Fig. 7c: QC-SAC's ablations",
        ("QC-SAC", "QC-SAC w/o SDDU", "QC-SAC w/o QNfD", "QC-SAC w/o QNfD, SDDU"),
    ),
}
PAPER_SUCCESS = {"QC-SAC": 0.818, "BC-SAC": 0.346, "SAC": 0.190, "BC": 0.0}
"""The paper's Table I (500 test episodes, one run each as far as the paper says)."""
COMPARISONS = (
    ("QC-SAC", "BC-SAC"),
    ("QC-SAC", "SAC"),
    ("QC-SAC", "BC"),
    ("QC-SAC", "QC-SAC w/o SDDU"),
    ("QC-SAC", "QC-SAC w/o QNfD"),
    ("QC-SAC", "QC-SAC w/o QNfD, SDDU"),
    ("QC-SAC w/o SDDU", "QC-SAC w/o QNfD"),
    ("SAC + QNfD + SDDU", "SAC"),
    ("BC-SAC + QNfD + SDDU", "BC-SAC"),
    ("BC + SDDU", "BC"),
    ("QC-SAC", "SAC + QNfD + SDDU"),
    ("QC-SAC", "BC-SAC + QNfD + SDDU"),
)
"""The paper's claims as pairs: the first is claimed better than the second. Table I; Fig. 7c
(each element's removal hurts, QNfD's most); Fig. 7b (QNfD and SDDU lift each baseline
slightly, and it "still records significantly lower rewards compared to the proposed
QC-SAC": QCO is what the baselines lack)."""
ORDER = tuple(dict.fromkeys(name for _, names in FIGURES.values() for name in names))
LATE = (2000, 3000)
"""The episodes over which the held-out success slope is taken: the paper says QC-SAC
without SDDU declines after about 2,000 episodes."""
CONFIG_KEYS = frozenset({"method", "ablation", "qnfd", "sddu", "seed", "resolved", "demos"})
NOT_COMPARED = frozenset({"episodes", "device", "eval_every", "eval_episodes", "checkpoint_every", "status_every"})


def configuration(settings: dict[str, Any]) -> str:
    """The paper's name of a run's learner configuration."""
    method, ablation = settings["method"], settings.get("ablation", "full")
    if method == "qcsac":
        return {
            "full": "QC-SAC",
            "no-sddu": "QC-SAC w/o SDDU",
            "no-qnfd": "QC-SAC w/o QNfD",
            "none": "QC-SAC w/o QNfD, SDDU",
        }[ablation]
    base = {"sac": "SAC", "bcsac": "BC-SAC", "bc": "BC"}[method]
    extras = [name for name in ("qnfd", "sddu") if settings.get(name)]
    return base + "".join(f" + {name.upper().replace('QNFD', 'QNfD')}" for name in extras)


def configuration_name(settings: dict[str, Any]) -> str:
    """:func:`configuration`, with a demonstration file of the run's own named after it
    (``QC-SAC (oracle-demos-200-s0-v3)``): the same learner on other demonstrations."""
    name = configuration(settings)
    demos = settings.get("demos")
    return name if not demos else f"{name} ({Path(str(demos)).stem})"


def by_configuration(runs: list[RunRecord]) -> dict[str, list[RunRecord]]:
    """Runs by configuration in the paper's order, seeds ascending; a run that differs
    from the others in anything but configuration, seed and reporting is a ValueError."""
    groups: dict[str, list[RunRecord]] = {}
    for r in runs:
        groups.setdefault(configuration_name(r.settings), []).append(r)
    _check_one_study(runs)
    ordered = {name: sorted(groups[name], key=lambda r: r.seed) for name in ORDER if name in groups}
    return ordered | {name: groups[name] for name in groups if name not in ordered}


def _check_one_study(runs: list[RunRecord]) -> None:
    """Every run agrees with the first in each setting but configuration, seed and
    reporting; BC-SAC's own settings (``bc_*``) are compared among BC-SAC runs only."""
    first = runs[0]
    first_bcsac = next((r for r in runs if r.settings["method"] == "bcsac"), None)
    for r in runs:
        keys = (set(r.settings) | set(first.settings)) - CONFIG_KEYS - NOT_COMPARED
        differ = [k for k in keys if not k.startswith("bc_") and r.settings.get(k) != first.settings.get(k)]
        if r.settings["method"] == "bcsac" and first_bcsac is not None:
            differ += [k for k in keys if k.startswith("bc_") and r.settings.get(k) != first_bcsac.settings.get(k)]
        if differ:
            raise ValueError(f"{r.name} differs from the study's other runs in {', '.join(sorted(differ))}")


@dataclass
class Row:
    """One configuration's line of Table I."""

    name: str
    seeds: list[int]
    per_seed: list[float | None]
    mean: float | None
    iqm: dict[str, Any] | None
    among_avoidable: float | None
    failures: dict[str, list[float]]
    """Outcome → [avoidable, not found], mean per scored run."""
    episodes: float
    env_steps: float
    hours: float
    paper: float | None
    solved: list[int] | None
    """Test scenarios (indices) that at least one of its runs succeeds in."""
    success_not_found: int | None
    """Successes, over its runs, in scenarios the oracle found no way through (its bound: 0)."""


def table_rows(groups: dict[str, list[RunRecord]], failure_labels: tuple[str, ...]) -> list[Row]:
    """Table I's numbers (``failure_labels``: its benchmark version's failure columns)."""
    rows = []
    for name, runs in groups.items():
        # Aggregates only over a configuration whose every run is scored.
        scored = [r.test for r in runs if r.test is not None]
        complete = len(scored) == len(runs)
        split = complete and all("oracle" in t for t in scored)
        rates = [float(t["success_rate"]) for t in scored]
        rows.append(
            Row(
                name=name,
                seeds=[r.seed for r in runs],
                per_seed=[float(r.test["success_rate"]) if r.test else None for r in runs],
                mean=float(np.mean(rates)) if complete else None,
                iqm=iqm_interval(rates) if complete and len(rates) >= MIN_RUNS else None,
                among_avoidable=float(np.mean([t["oracle"]["success_among_avoidable"] for t in scored]))
                if split
                else None,
                failures={
                    f: [
                        float(np.mean([t["oracle"]["failures"][f][k] for t in scored]))
                        for k in ("avoidable", "not_found")
                    ]
                    for f in failure_labels
                }
                if split
                else {},
                episodes=float(np.mean([r.episodes for r in runs])),
                env_steps=float(np.mean([r.env_steps for r in runs])),
                hours=float(np.mean([r.wall_s for r in runs])) / 3600,
                paper=PAPER_SUCCESS.get(name),
                solved=sorted(set().union(*(_successes(t) for t in scored)))
                if complete and all("episode_outcomes" in t for t in scored)
                else None,
                success_not_found=sum(int(t["oracle"]["success_on_not_found"]) for t in scored)
                if split and all("success_on_not_found" in t["oracle"] for t in scored)
                else None,
            )
        )
    return rows


def won(test: dict[str, Any]) -> np.ndarray:
    """(scenarios,) True where the scored run succeeded (a score's ``episode_outcomes``)."""
    return np.array([outcome == Outcome.SUCCESS.label for outcome in test["episode_outcomes"]], dtype=bool)


def _successes(test: dict[str, Any]) -> set[int]:
    return {int(k) for k in np.flatnonzero(won(test))}


def _pct(x: float | None) -> str:
    return "–" if x is None else f"{100 * x:.1f}%"


def markdown(
    rows: list[Row],
    paired: list[dict[str, Any]] | None = None,
    slopes: list[dict[str, Any]] | None = None,
    *,
    failure_labels: tuple[str, ...],
) -> str:
    """Table I as Markdown, with its footnotes (``failure_labels``: its version's failure columns)."""
    head = [
        "configuration",
        "paper",
        "seeds",
        "test success per seed",
        "mean",
        "IQM [95% CI over runs]",
        "among avoidable",
        *(f"{f} (avoid. / not found)" for f in failure_labels),
        "episodes",
        "env steps",
        "train h",
    ]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        iqm = "–" if r.iqm is None else f"{100 * r.iqm['iqm']:.1f}% [{100 * r.iqm['ci95'][0]:.1f}, "
        iqm += "" if r.iqm is None else f"{100 * r.iqm['ci95'][1]:.1f}]"
        cells = [
            r.name,
            _pct(r.paper),
            " ".join(map(str, r.seeds)),
            " ".join(_pct(x) for x in r.per_seed),
            _pct(r.mean),
            iqm,
            _pct(r.among_avoidable),
            *(f"{r.failures[f][0]:.1f} / {r.failures[f][1]:.1f}" if r.failures else "–" for f in failure_labels),
            f"{r.episodes:,.0f}",
            f"{r.env_steps:,.0f}",
            f"{r.hours:.2f}",
        ]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n" + footnotes(rows, paired, slopes)


def improvements(rows: list[Row]) -> list[dict[str, Any]]:
    """rliable's probability of improvement for each of the paper's pairs whose two
    configurations have every run scored, three or more each."""
    rates = {r.name: [x for x in r.per_seed if x is not None] for r in rows if r.mean is not None}
    return [
        {"better": a, "than": b, **improvement_probability(rates[a], rates[b])}
        for a, b in COMPARISONS
        if len(rates.get(a, [])) >= MIN_RUNS and len(rates.get(b, [])) >= MIN_RUNS
    ]


def _success_matrix(runs: list[RunRecord]) -> np.ndarray | None:
    """(runs, scenarios): 1 where the run succeeds in the test scenario; None unless every run is scored."""
    tests = [r.test for r in runs]
    if not tests or any(t is None or "episode_outcomes" not in t for t in tests):
        return None
    return np.array([won(t) for t in tests if t is not None], dtype=float)


def paired_tests(groups: dict[str, list[RunRecord]]) -> list[dict[str, Any]]:
    """The per-scenario paired test of each of the paper's pairs whose runs are all scored."""
    matrices = {name: _success_matrix(runs) for name, runs in groups.items()}
    pairs = []
    for a, b in COMPARISONS:
        x, y = matrices.get(a), matrices.get(b)
        if x is not None and y is not None and x.shape[1] == y.shape[1]:
            pairs.append({"better": a, "than": b, **paired_over_scenarios(x, y)})
    return pairs


def late_slopes(groups: dict[str, list[RunRecord]]) -> list[dict[str, Any]]:
    """Per configuration, each run's least-squares slope of held-out success over episodes
    LATE (points per 1,000 episodes), and their mean with a t interval over runs (two or
    more runs that trained through LATE)."""
    start, end = LATE
    result = []
    for name, runs in groups.items():
        per_run = {}
        for r in runs:
            late = [p for p in r.curve if start <= p.episode <= end]
            if r.episodes >= end and len(late) >= 3:
                episodes = np.array([p.episode for p in late])
                success = 100 * np.array([p.success_rate for p in late])
                per_run[r.name] = 1000 * slope(episodes, success)
        if len(per_run) >= 2:
            result.append(
                {
                    "configuration": name,
                    "episodes": list(LATE),
                    "per_run": per_run,
                    **mean_interval(list(per_run.values())),
                }
            )
    return result


def footnotes(
    rows: list[Row], paired: list[dict[str, Any]] | None = None, slopes: list[dict[str, Any]] | None = None
) -> str:
    """What the runs solve together, whether any beat the oracle's bound, the probability
    that one configuration's run beats another's, the paired test over scenarios, and the
    late slope of the held-out success."""
    lines = []
    pairs = improvements(rows)
    if pairs:
        lines.append(
            "\nProbability of improvement (rliable: that a run of the first scores above a run of the "
            "second; 95% CI over runs): "
            + "; ".join(
                f"{p['better']} over {p['than']} {p['probability']:.2f} [{p['ci95'][0]:.2f}, {p['ci95'][1]:.2f}]"
                for p in pairs
            )
            + "."
        )
    if paired:
        lines.append(
            "\nPaired over the test scenarios (first − second in test success, points, with a paired bootstrap "
            "95% CI over scenarios; scenarios where the first's runs do better / worse; exact sign test): "
            + "; ".join(
                f"{p['better']} − {p['than']} {100 * p['difference']:+.1f} [{100 * p['ci95'][0]:+.1f}, "
                f"{100 * p['ci95'][1]:+.1f}], {p['wins']} / {p['losses']}, p = {p['sign_test_p']:.2g} "
                f"({p['runs'][0]} against {p['runs'][1]} runs)"
                for p in paired
            )
            + "."
        )
    if slopes:
        start, end = LATE
        lines.append(
            f"\nHeld-out success slope over episodes {start:,}–{end:,} (points per 1,000 episodes; mean "
            "[t 95% CI over runs]): "
            + "; ".join(
                f"{s['configuration']} {s['mean']:+.1f} [{s['ci95'][0]:+.1f}, {s['ci95'][1]:+.1f}] ({s['runs']} runs)"
                for s in slopes
            )
            + "."
        )
    solved = [r for r in rows if r.solved is not None]
    if solved:
        union = set().union(*(r.solved or [] for r in solved))
        lines.append(
            "\nTest scenarios solved by at least one seed: "
            + ", ".join(f"{r.name} {len(r.solved or [])}" for r in solved)
            + f"; by at least one run of these: {len(union)}."
        )
    bounded = [r for r in rows if r.success_not_found is not None]
    if bounded:
        runs = sum(len(r.seeds) for r in bounded)
        found = sum(r.success_not_found or 0 for r in bounded)
        lines.append(
            f"\nSuccesses in the scenarios the oracle found no way through: {found} in {runs} runs"
            + (" (no run beats the oracle)." if found == 0 else " (these scenarios were avoidable after all).")
        )
    return "\n".join(lines) + ("\n" if lines else "")


def _moving_mean(x: np.ndarray, window: int) -> np.ndarray:
    if len(x) == 0:
        return x
    kernel = np.ones(min(window, len(x))) / min(window, len(x))
    full = np.convolve(x, kernel, mode="full")[: len(x)]
    counts = np.minimum(np.arange(1, len(x) + 1), len(kernel))
    smoothed: np.ndarray = full * len(kernel) / counts
    return smoothed


def _band(ax: Any, xs: list[np.ndarray], ys: list[np.ndarray], colour: str, label: str) -> None:
    """Each seed faint, then mean ± std over the seeds up to the shortest one."""
    for x, y in zip(xs, ys):
        ax.plot(x, y, color=colour, alpha=0.25, linewidth=0.8)
    n = min(len(y) for y in ys)
    if n == 0:
        return
    stack = np.stack([y[:n] for y in ys])
    mean, std = stack.mean(axis=0), stack.std(axis=0)
    x = xs[0][:n]
    ax.plot(x, mean, color=colour, linewidth=2.2, label=f"{label} ({len(ys)} seed{'s' if len(ys) > 1 else ''})")
    ax.fill_between(x, mean - std, mean + std, color=colour, alpha=0.18, linewidth=0)


def figure(key: str, groups: dict[str, list[RunRecord]], out: Path) -> bool:
    """One of Fig. 7a–c as a PNG; False when none of its configurations has runs."""
    title, names = FIGURES[key]
    present = {name: groups[name] for name in names if name in groups}
    if not present:
        return False
    matplotlib = require("matplotlib", "study", "the report's figures")
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    with plt.rc_context({"font.size": 13, "axes.titlesize": 14, "legend.fontsize": 11}):
        fig, axes = plt.subplots(2, 2, figsize=(15, 10), constrained_layout=True)
        (ret, held), (final, demos) = axes
        for i, (name, runs) in enumerate(present.items()):
            colour = colours[i % len(colours)]
            xs = [np.array([e.episode for e in r.training]) for r in runs]
            ys = [_moving_mean(np.array([e.episode_return for e in r.training]), SMOOTHING) for r in runs]
            _band(ret, xs, ys, colour, name)
            curves = [r for r in runs if r.curve]
            if curves:
                _band(
                    held,
                    [np.array([p.episode for p in r.curve]) for r in curves],
                    [100 * np.array([p.success_rate for p in r.curve]) for r in curves],
                    colour,
                    name,
                )
            if all(r.settings.get("resolved", {}).get("sddu") for r in runs):
                sizes = [np.array([e.demo_episodes for e in r.training], dtype=float) for r in runs]
                _band(demos, xs, sizes, colour, name)
        ret.set(
            xlabel="training episode",
            ylabel="episode return",
            title=f"training return ({SMOOTHING}-episode moving mean; mean ± std over seeds)",
        )
        held.set(xlabel="training episode", ylabel="held-out success [%]", title="held-out success (mean ± std)")
        demos.set(xlabel="training episode", ylabel="demonstration episodes", title="SDDU's demonstration set")
        _interval_panel(final, present, colours)
        for ax in (ret, held, demos):
            ax.grid(alpha=0.3)
            if ax.get_legend_handles_labels()[0]:
                ax.legend(loc="best")
        fig.suptitle(title, fontsize=16)
        out.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(out, dpi=100, metadata={"Software": None})
        plt.close(fig)
    return True


def _interval_panel(ax: Any, present: dict[str, list[RunRecord]], colours: list[str]) -> None:
    """rliable's interval estimates of the final test success: IQM and mean, 95% bootstrap CIs."""
    rl_metrics = require("rliable.metrics", "study", "the interval estimates")
    scored = {
        name: np.array([[r.test["success_rate"]] for r in runs if r.test is not None], dtype=float)
        for name, runs in present.items()
    }
    scored = {k: v for k, v in scored.items() if len(v) >= 2}
    ax.set(title="final test success: IQM and mean, 95% bootstrap CI over runs", xlabel="test success [%]")
    ax.set_xlim(0, 100)
    if not scored:
        ax.set_yticks([])
        ax.text(0.5, 0.5, "fewer than two scored runs\nin every configuration so far", ha="center", va="center",
                transform=ax.transAxes)  # fmt: skip
        return
    point, interval = interval_estimates(
        scored, lambda x: np.array([rl_metrics.aggregate_iqm(x), rl_metrics.aggregate_mean(x)])
    )
    names = list(scored)
    for i, name in enumerate(names):
        colour = colours[list(present).index(name) % len(colours)]
        for j, (offset, marker) in enumerate(((0.12, "o"), (-0.12, "s"))):
            lo, hi = 100 * interval[name][:, j]
            ax.plot([lo, hi], [i + offset] * 2, color=colour, linewidth=6, alpha=0.45, solid_capstyle="butt")
            ax.plot(100 * point[name][j], i + offset, marker, color=colour, markersize=8)
    ax.set_yticks(range(len(names)), [f"{n}\n({len(scored[n])} runs)" for n in names])
    ax.set_ylim(len(names) - 0.5, -0.5)
    ax.plot([], [], "ko", label="IQM")
    ax.plot([], [], "ks", label="mean")
    ax.legend(loc="lower right")
    ax.grid(alpha=0.3, axis="x")
    ax.set_xlim(0, 100)


def run_values(groups: dict[str, list[RunRecord]]) -> contrasts.Values:
    """Each configuration's per-run measure for :mod:`~qcsac.study.contrasts`: test success of
    its scored runs (None until every run is scored), or their mean held-out success over
    :data:`~qcsac.study.contrasts.EARLY` (None until every run has trained through it)."""

    def values(name: str, measure: str) -> list[float] | None:
        runs = groups.get(name)
        if not runs:
            return None
        if measure == "test":
            scored = [float(r.test["success_rate"]) for r in runs if r.test is not None]
            return scored if len(scored) == len(runs) else None
        first, last = contrasts.EARLY
        early = [[p.success_rate for p in r.curve if first <= p.episode <= last] for r in runs if r.episodes >= last]
        return [float(np.mean(e)) for e in early] if len(early) == len(runs) and all(early) else None

    return values


def write_report(runs: list[RunRecord], out: Path, benchmark: str) -> list[Path]:
    """Writes table1.md, the figures that have runs, and report.json into ``out``, for runs
    scored on version ``benchmark`` (the paper's Table I and Fig. 7 are v2's)."""
    failure_labels = rules(benchmark).failure_labels
    groups = by_configuration(runs)
    rows = table_rows(groups, failure_labels)
    paired, slopes = paired_tests(groups), late_slopes(groups)
    table = markdown(rows, paired, slopes, failure_labels=failure_labels)
    # v3's study has a protocol with a family of contrasts over runs (results/study-v3/README.md).
    family = contrasts.family(contrasts.V3_PROTOCOL, run_values(groups)) if benchmark == "v3" else None
    if family is not None:
        table += "\n## Contrasts over runs (the protocol's family, Holm-adjusted)\n\n" + contrasts.markdown(family)
    written = [write_atomic(out / "table1.md", table)]
    for key in FIGURES:
        path = out / f"fig{key}.png"
        if figure(key, groups, path):
            written.append(path)
    summary = {
        "benchmark": benchmark,
        "configurations": [row.__dict__ for row in rows],
        "improvement": improvements(rows),
        "paired_over_scenarios": paired,
        "late_slope": slopes,
        **({"contrasts": family} if family is not None else {}),
        "smoothing_episodes": SMOOTHING,
        "runs": {name: [r.name for r in group] for name, group in groups.items()},
    }
    written.append(write_json(out / "report.json", summary))
    return written
