"""``python -m qcsac.study.margin CONDITIONS``: one method's margin over another, condition by
condition, in numbers and one figure (docs/studies.md, Margins by condition).

    python -m qcsac.study.margin results/why-v2/margin/conditions.json \\
        --plot results/why-v2/margin/margin.png --json results/why-v2/margin/margin.json

The conditions file (JSON) names what is compared (and, optionally, a ``reference`` note for
the axis, such as the paper's margin) and, per condition, the run folders of
each side as glob patterns relative to the file's folder::

    {"arm": "QC-SAC", "control": "SAC",
     "conditions": [{"name": "200 scripted demonstrations (Table I)", "group": "demonstrations",
                     "arm": ["../../study-v2/runs/qcsac-full-s*-5a8727"],
                     "control": ["../../study-v2/runs/sac-s*-5a8727"]}]}

Per condition: the margin (the arm's mean test success minus the control's, in points) with
two intervals, Welch's t interval over runs (two or more a side: it carries the seed-to-seed
variance, and unlike a percentile bootstrap it keeps its 95% at three runs a side) and the
paired bootstrap over the shared test scenarios
(:func:`~qcsac.study.stats.paired_over_scenarios`: the power of 500 pairs, but conditional
on these runs), the sign test and rliable's probability of improvement (three runs a side).
A matched run folder not scored yet is left out with a warning; a condition with no scored
run on a side is listed as not run, so the figure shows the whole plan as it fills in.
Every score must be of the same test scenarios (as ``qcsac.study.compare`` checks).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from qcsac._cli import Parser, UsageError, add_eval_seed, run
from qcsac._io import warn, write_json
from qcsac.extras import require
from qcsac.run_folder import read_json, score_file_name
from qcsac.scoring import TEST_EPISODES
from qcsac.sim import BENCHMARKS
from qcsac.study.compare import check_same_scenarios, compare, load_arm, percent, with_interval
from qcsac.study.stats import welch_interval

PROG = "python -m qcsac.study.margin"
SIDES = ("arm", "control")


@dataclass(frozen=True)
class Condition:
    """One condition: its name, the group it is drawn in, and each side's run folders."""

    name: str
    group: str
    arm: tuple[Path, ...]
    control: tuple[Path, ...]
    base: Path
    """The conditions file's folder, which the patterns are relative to."""


def _folders(patterns: Any, base: Path, where: str) -> tuple[Path, ...]:
    if not isinstance(patterns, list) or not all(isinstance(p, str) and p for p in patterns):
        raise UsageError(f"{where}: a list of run-folder glob patterns is needed")
    found: dict[Path, Path] = {}  # one entry per folder, however it is spelled
    for pattern in patterns:
        if Path(pattern).is_absolute():
            raise UsageError(f"{where}: {pattern!r} is absolute; patterns are relative to the conditions file's folder")
        try:
            matches = sorted(base.glob(pattern))
        except ValueError as err:
            raise UsageError(f"{where}: {pattern!r} is not a glob pattern ({err})") from None
        for p in matches:
            if p.is_dir():
                found.setdefault(p.resolve(), p)
    return tuple(sorted(found.values()))


def read_conditions(path: Path) -> tuple[dict[str, str], list[Condition]]:
    """The two sides' names and the conditions of a conditions file, its patterns resolved."""
    data = read_json(path)
    if not isinstance(data, dict) or not isinstance(data.get("conditions"), list) or not data["conditions"]:
        raise UsageError(f"{path}: a conditions file is a JSON object with a non-empty list 'conditions'")
    names = {side: str(data.get(side, side)) for side in SIDES}
    if data.get("reference") is not None:
        names["reference"] = str(data["reference"])
    conditions: list[Condition] = []
    for i, entry in enumerate(data["conditions"]):
        where = f"{path}: condition {i + 1}"
        if not isinstance(entry, dict) or not isinstance(entry.get("name"), str) or not entry["name"]:
            raise UsageError(f"{where}: each condition needs a 'name'")
        where = f"{path}: condition {entry['name']!r}"
        missing = [side for side in SIDES if side not in entry]
        if missing:
            raise UsageError(f"{where}: no {' or '.join(repr(m) for m in missing)} run patterns")
        sides = {side: _folders(entry[side], path.parent, f"{where}, {side!r}") for side in SIDES}
        overlap = {p.resolve() for p in sides["arm"]} & {p.resolve() for p in sides["control"]}
        if overlap:
            raise UsageError(f"{where}: {min(overlap)} is on both sides")
        conditions.append(
            Condition(entry["name"], str(entry.get("group", "")), sides["arm"], sides["control"], path.parent)
        )
    if len({c.name for c in conditions}) != len(conditions):
        raise UsageError(f"{path}: condition names must differ")
    return names, conditions


def margin(
    condition: Condition, eval_seed: int, episodes: int, rescore: str | None
) -> tuple[dict[str, Any], dict[Path, Any]]:
    """One condition's row, and the scores it read (by run folder)."""

    def shown(p: Path) -> str:  # as the conditions file names it
        return os.path.relpath(p, condition.base)

    runs = {side: [shown(p) for p in getattr(condition, side)] for side in SIDES}
    row: dict[str, Any] = {"name": condition.name, "group": condition.group, "runs": runs}
    name = score_file_name(eval_seed, episodes, rescore)
    scored = {side: [p for p in getattr(condition, side) if (p / name).exists()] for side in SIDES}
    unscored = [shown(p) for side in SIDES for p in getattr(condition, side) if p not in scored[side]]
    for run_ in unscored:
        warn(f"condition {condition.name!r}: {run_} has no {name} yet; left out")
    row["unscored"] = unscored
    row["scored"] = {side: len(scored[side]) for side in SIDES}
    if not (scored["arm"] and scored["control"]):
        return row | {"ran": False}, {}
    arm, arm_scores = load_arm("arm", scored["arm"], eval_seed, episodes, rescore)
    control, control_scores = load_arm("control", scored["control"], eval_seed, episodes, rescore)
    against = compare([arm, control], control.name)[0]  # the arm's row: P(improvement) and the paired test
    row |= {
        "ran": True,
        "success_per_run": {"arm": arm.rates, "control": control.rates},
        "mean": {"arm": float(np.mean(arm.rates)), "control": float(np.mean(control.rates))},
        "margin": float(np.mean(arm.rates) - np.mean(control.rates)),
        "over_runs": welch_interval(arm.rates, control.rates) if min(len(arm.rates), len(control.rates)) >= 2 else None,
        "improvement": against["improvement"],
        "paired": against["paired"],
    }
    return row, dict(zip(arm.runs, arm_scores)) | dict(zip(control.runs, control_scores))


def _points(x: float) -> str:
    return f"{100 * x:+.1f}"


def _not_run(names: dict[str, str], row: dict[str, Any]) -> str:
    """What a condition not run yet lacks: "not run yet", or the side with no scored run and the other's count."""
    scored = row["scored"]
    missing = [side for side in SIDES if not scored[side]]
    if len(missing) == len(SIDES):
        return "not run yet"
    present = next(side for side in SIDES if scored[side])
    return f"{names[missing[0]]} not run yet ({names[present]}: {scored[present]} scored)"


def markdown(names: dict[str, str], rows: list[dict[str, Any]]) -> str:
    """The margins as a Markdown table (points; intervals 95%)."""
    a, c = names["arm"], names["control"]
    head = ["condition", f"runs ({a} / {c})", f"mean {a}", f"mean {c}", "margin, points",
            "[95% CI over runs, Welch]", "[95% CI over scenarios]", "scenarios won / lost", "sign test p",
            f"P({a} > {c})"]  # fmt: skip
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        if not r["ran"]:
            lines.append(f"| {r['name']} | {_not_run(names, r)} | " + " | ".join(["–"] * (len(head) - 2)) + " |")
            continue
        runs, p, imp = r["success_per_run"], r["paired"], r["improvement"]
        over = r["over_runs"]
        cells = [
            r["name"],
            f"{len(runs['arm'])} / {len(runs['control'])}",
            percent(r["mean"]["arm"]),
            percent(r["mean"]["control"]),
            _points(r["margin"]),
            "–" if over is None else f"[{_points(over['ci95'][0])}, {_points(over['ci95'][1])}]",
            f"[{_points(p['ci95'][0])}, {_points(p['ci95'][1])}]",
            f"{p['wins']} / {p['losses']}",
            f"{p['sign_test_p']:.2g}",
            "–" if imp is None else with_interval(imp["probability"], imp["ci95"], 1.0, 2),
        ]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def plot_margins(names: dict[str, str], rows: list[dict[str, Any]], out: Path, title: str) -> None:
    """A forest plot: per condition the margin (dot), its interval over runs (the wide bar:
    the answer to "would other seeds agree") and over the shared scenarios (the thin line with
    caps: these runs only), grouped; conditions not run yet are listed in grey."""
    matplotlib = require("matplotlib", "study", "the margin figure")
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    labels: list[tuple[str, bool]] = []  # (text, is a group heading)
    ys: dict[str, float] = {}
    group = None
    for r in rows:
        if r["group"] != group:
            group = r["group"]
            if group:
                labels.append((group, True))
        ys[r["name"]] = len(labels)
        labels.append((r["name"], False))
    fig, ax = plt.subplots(figsize=(9.5, 0.42 * len(labels) + 1.4), constrained_layout=True)
    ax.axvline(0, color="0.4", linewidth=1)
    reach = [0.0]
    for r in rows:
        y = ys[r["name"]]
        if not r["ran"]:
            ax.text(
                0,
                y,
                _not_run(names, r),
                va="center",
                ha="center",
                color="0.55",
                fontsize=9,
                bbox={"facecolor": "white", "edgecolor": "none", "pad": 1},
                zorder=5,
            )  # over the zero line
            continue
        m, p, over = 100 * r["margin"], [100 * v for v in r["paired"]["ci95"]], r["over_runs"]
        if over is not None:
            lo, hi = (100 * v for v in over["ci95"])
            ax.plot([lo, hi], [y, y], color="tab:blue", linewidth=7, alpha=0.35, solid_capstyle="butt",
                    label="95% CI over runs (Welch's t)")  # fmt: skip
            reach += [lo, hi]
        ax.errorbar([m], [y], xerr=[[m - p[0]], [p[1] - m]], fmt="o", color="black", markersize=5, capsize=4,
                    linewidth=1.2, label="95% CI over the shared test scenarios (paired; these runs only)")  # fmt: skip
        runs = r["success_per_run"]
        imp = r["improvement"]
        note = f"{len(runs['arm'])} / {len(runs['control'])} runs"
        if imp is not None:
            note += f", P(>) {imp['probability']:.2f} [{imp['ci95'][0]:.2f}, {imp['ci95'][1]:.2f}]"
        ax.annotate(note, (1.0, y), xycoords=("axes fraction", "data"), xytext=(6, 0), textcoords="offset points",
                    va="center", fontsize=8, color="0.3")  # fmt: skip
        reach += p
    ax.set_yticks(range(len(labels)), [text for text, _ in labels])
    for tick, (_, heading) in zip(ax.get_yticklabels(), labels):
        tick.set_fontweight("bold" if heading else "normal")
    ax.set_ylim(len(labels) - 0.5, -0.5)
    span = max(abs(min(reach)), abs(max(reach)), 5.0) * 1.15
    ax.set_xlim(-span, span)
    reference = f" ({names['reference']})" if names.get("reference") else ""
    ax.set_xlabel(f"{names['arm']} − {names['control']}: test success, points{reference}")
    ax.set_title(title, fontsize=11)
    ax.grid(axis="x", alpha=0.3)
    handles, legend_labels = ax.get_legend_handles_labels()
    unique = dict(zip(legend_labels, handles))
    if unique:
        fig.legend(unique.values(), unique.keys(), fontsize=8, loc="outside lower center", ncols=2)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=120)
    plt.close(fig)


def _written_here(path: Path) -> bool:
    try:
        return bool(read_json(path).get("written_by") == PROG)
    except (OSError, ValueError, AttributeError):
        return False


def _main(argv: list[str] | None = None) -> int:
    parser = Parser(prog=PROG, description=(__doc__ or "").splitlines()[0])
    parser.add_argument("conditions", type=Path, help="the conditions file (JSON; see the module's docs)")
    add_eval_seed(parser, "the test scenarios of the scores")
    parser.add_argument("--episodes", type=int, default=TEST_EPISODES, help=f"test scenarios (default {TEST_EPISODES})")
    parser.add_argument("--rescore", choices=BENCHMARKS, help="the runs' re-scores on this version instead")
    parser.add_argument("--plot", type=Path, help="write the figure here (.png, .pdf, .svg)")
    parser.add_argument("--title", help="the figure's title")
    parser.add_argument(
        "--json",
        type=Path,
        help="also write the numbers here (rewritten on the next call: "
        "a file this command did not write is never replaced)",
    )
    args = parser.parse_args(argv)
    if not args.conditions.is_file():
        raise UsageError(f"{args.conditions}: no such conditions file")
    if args.json is not None and args.json.exists() and not _written_here(args.json):
        raise UsageError(f"--json {args.json} exists and is not this command's: it is never written over")
    names, conditions = read_conditions(args.conditions)
    rows: list[dict[str, Any]] = []
    scored: dict[Path, Any] = {}
    for condition in conditions:
        row, scores = margin(condition, args.eval_seed, args.episodes, args.rescore)
        rows.append(row)
        scored |= scores
    if not scored:
        raise UsageError(f"{args.conditions}: no condition has runs on both sides yet")
    benchmark = check_same_scenarios(scored)
    print(f"benchmark {benchmark}, {args.episodes} test scenarios of evaluation seed {args.eval_seed}")
    print(markdown(names, rows), end="")
    if args.plot is not None:
        title = args.title or f"{names['arm']}'s margin over {names['control']} by condition (benchmark {benchmark})"
        plot_margins(names, rows, args.plot, title)
    if args.json is not None:
        head = {"written_by": PROG, "benchmark": benchmark, "eval_seed": args.eval_seed, "episodes": args.episodes}
        write_json(args.json, head | names | {"conditions": rows})
    return 0


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``python -m qcsac.study.margin``."""
    return run(_main, argv, PROG)


if __name__ == "__main__":
    raise SystemExit(main())
