"""``python -m qcsac.study ROOT``: a seed study's numbers, intervals and figure (docs/studies.md)."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

from qcsac._cli import Parser, UsageError, add_eval_seed, add_threads, run
from qcsac._io import write_json
from qcsac.run_folder import score_file_name
from qcsac.scoring import TEST_EPISODES
from qcsac.sim import BENCHMARKS
from qcsac.study.records import RunRecord, load_runs, policy_digest
from qcsac.study.summary import GroupSummary, group_runs, summarize_groups


def evaluate_run(run_: RunRecord, episodes: int, seed: int, threads: int | None, rescore: str | None = None) -> None:
    """Scores the run's last policy on the test scenarios (``qcsac.scoring.score``, with the
    oracle's labels where they exist) into its folder, noting the episodes it had trained
    and the weights' digest: on the run's own benchmark version, or re-scored on version
    ``rescore`` into a file of its own. A file of that name the study did not write is refused."""
    from qcsac.learn.hardware import capability
    from qcsac.oracle.labels import labels_for
    from qcsac.policy import load_policy
    from qcsac.scoring import score

    benchmark = rescore or run_.benchmark
    trained = {"trained_benchmark": run_.benchmark} if rescore else {}
    out = run_.path / score_file_name(seed, episodes, rescore)
    if out.exists() and "run_episodes" not in json.loads(out.read_text()):
        raise UsageError(f"{out} was not written by qcsac.study; move it away to score {run_.name}")
    again = " again (it trained on since)" if out.exists() else ""
    print(
        f"scoring {run_.name}{again} on {benchmark}: {run_.episodes} episodes trained, {episodes} test scenarios",
        file=sys.stderr,
    )
    digest = policy_digest(run_.path)
    config = run_.settings.get("config") or None
    labels = labels_for(None, episodes, seed, config, benchmark=benchmark)
    summary, _ = score(load_policy(run_.path), run_.path, episodes, seed, config, threads, labels, benchmark=benchmark)
    # The CPU matters to the returns, not the outcomes (docs/learners.md, reproducibility).
    scored_on = {k: v for k, v in capability().items() if k in ("cpu", "torch_cpu_capability")}
    write_json(out, summary | trained | {"run_episodes": run_.episodes, "policy_sha256": digest, "eval_seed": seed,
                                         "scored_on": scored_on})  # fmt: skip


def relabel(runs: list[RunRecord], episodes: int, seed: int, rescore: str | None = None) -> None:
    """Recomputes each scored run's oracle split from its per-episode outcomes under the
    labels as they are now (the search's, with the policies' merged in); no episode is
    replayed. A score whose split is unchanged is left alone."""
    from qcsac.oracle.labels import labels_for
    from qcsac.scoring import oracle_split
    from qcsac.sim import Outcome

    by_label = {o.label: o for o in Outcome}
    for r in runs:
        if r.test is None:
            continue
        benchmark = rescore or r.benchmark
        found = labels_for(None, episodes, seed, r.settings.get("config") or None, benchmark=benchmark)
        if found is None:
            continue
        split = oracle_split([by_label[o] for o in r.test["episode_outcomes"]], found, benchmark=benchmark)
        if r.test.get("oracle") != split:
            write_json(r.path / score_file_name(seed, episodes, rescore), r.test | {"oracle": split})
            print(
                f"relabelled {r.name}: {split['success_among_avoidable']:.1%} among {split['avoidable']}",
                file=sys.stderr,
            )


def prove_labels(
    runs: list[RunRecord], episodes: int, seed: int, folder: Path, threads: int | None, rescore: str | None = None
) -> Path:
    """Writes into ``folder`` the policy labels of these runs' successes in scenarios the
    search found no way through (``qcsac.oracle.policy_labels``), on the runs' version or
    from their re-scores on ``rescore``; returns the file."""
    from qcsac.oracle.labels import find_search_labels, policy_labels_path
    from qcsac.oracle.policy_labels import policy_successes, save_policy_labels
    from qcsac.policy import load_policy

    if any(r.settings.get("config") for r in runs):
        raise UsageError("--policy-labels takes runs of the default simulator config only")
    benchmark = one_benchmark(runs, rescore)
    found = find_search_labels(seed, episodes, benchmark=benchmark)
    if found is None:
        raise UsageError(f"no oracle labels of {episodes} test scenarios of seed {seed}: python -m qcsac.oracle first")
    labels, path = found
    scored = [r.path for r in runs if r.test is not None]
    extra = policy_successes(
        labels, scored, load_policy, episodes, seed, threads, benchmark=benchmark, rescore=rescore is not None
    )
    out = folder / policy_labels_path(path).name
    save_policy_labels(out, labels, extra)
    for label in extra:
        print(f"test episode {label.episode}: avoidable, proved by {(label.source or {}).get('run')}", file=sys.stderr)
    return out


def one_benchmark(runs: list[RunRecord], rescore: str | None = None) -> str:
    """The one benchmark version these runs are scored on: theirs, or ``rescore``. Results of
    two versions are never pooled (nor re-scores of runs trained on two), so runs of several
    are a mistake that names them, and so is a re-score on the runs' own version."""
    versions = sorted({r.benchmark for r in runs})
    if len(versions) > 1:
        raise UsageError(
            f"these runs trained on benchmarks {', '.join(versions)}, whose results are never pooled: "
            "pick one with --where benchmark=VERSION"
        )
    if rescore == versions[0]:
        raise UsageError(f"--rescore {rescore}: these runs trained on {rescore}; their own scores are on it")
    return rescore or versions[0]


def parse_where(pairs: list[str]) -> dict[str, str]:
    """``KEY=VALUE`` filters as a dict."""
    where = {}
    for pair in pairs:
        key, sep, value = pair.partition("=")
        if not sep or not key:
            raise UsageError(f"--where takes KEY=VALUE, got {pair!r}")
        where[key] = value
    return where


def _matches(setting: Any, value: str) -> bool:
    """A setting equals a command-line value: as JSON (256, true, "bf16"), or as text."""
    try:
        return bool(setting == json.loads(value))
    except json.JSONDecodeError:
        return str(setting) == value


def select(runs: list[RunRecord], where: dict[str, str]) -> list[RunRecord]:
    """The runs whose settings match every ``where`` filter (none left is a mistake)."""
    for key in where:
        if all(key not in r.settings for r in runs):
            raise UsageError(f"--where {key}: no run has the setting {key!r}")
    kept = [r for r in runs if all(_matches(r.settings.get(k), v) for k, v in where.items())]
    if not kept:
        raise UsageError("--where " + " ".join(f"{k}={v}" for k, v in where.items()) + ": no run matches")
    return kept


def _percent(x: float | None) -> str:
    return "–" if x is None else f"{100 * x:.1f}%"


def _interval(pooled: dict[str, Any] | None) -> str:
    if pooled is None:
        return "–"
    lo, hi = pooled["ci95"]
    return f"{100 * pooled['rate']:.1f}% [{100 * lo:.1f}, {100 * hi:.1f}] ({pooled['success']}/{pooled['episodes']})"


def _iqm(iqm: dict[str, Any] | None) -> str:
    if iqm is None:
        return "–"
    lo, hi = iqm["ci95"]
    return f"{100 * iqm['iqm']:.1f}% [{100 * lo:.1f}, {100 * hi:.1f}]"


def table(summaries: list[GroupSummary]) -> str:
    """The groups as a Markdown table."""
    head = (
        "| group | seeds | episodes | env steps | train h | per run | test success, 95% CI | among avoidable, 95% CI "
        "| success per train h | IQM over runs, 95% CI |\n|---|---|---|---|---|---|---|---|---|---|"
    )
    rows = [
        f"| {s.label} | {' '.join(map(str, s.seeds))} | {s.episodes:.0f} | {s.env_steps:,.0f} | {s.wall_h:.2f} | "
        f"{' '.join(_percent(x) for x in s.per_run)} | {_interval(s.test)} | {_interval(s.among_avoidable)} | "
        f"{'–' if s.success_per_hour is None else f'{100 * s.success_per_hour:.1f}%/h'} | {_iqm(s.iqm)} |"
        for s in summaries
    ]
    return "\n".join([head, *rows])


def build_parser() -> Parser:
    """The command line."""
    parser = Parser(prog="python -m qcsac.study", description=__doc__)
    parser.add_argument("root", type=Path, help="a folder of run folders (a sweep's --root), or one run folder")
    parser.add_argument(
        "--by",
        nargs="+",
        default=None,
        metavar="KEY",
        help="group by these settings (default: those that differ, the seed apart)",
    )
    parser.add_argument(
        "--evaluate",
        type=int,
        default=None,
        metavar="N",
        help="first score every run not yet scored on N test scenarios",
    )
    parser.add_argument(
        "--where",
        nargs="+",
        default=[],
        metavar="KEY=VALUE",
        help="only the runs with these settings (hidden=256 precision=bf16)",
    )
    add_eval_seed(parser, "the test scenarios of the scores")
    parser.add_argument(
        "--episodes",
        type=int,
        default=TEST_EPISODES,
        help=f"test scenarios of the scores to read, without --evaluate (default: {TEST_EPISODES})",
    )
    add_threads(parser, "simulator")
    parser.add_argument("--plot", type=Path, default=None, help="write the curves figure here (.png, .pdf, .svg)")
    parser.add_argument("--title", default=None, help="the figure's title")
    parser.add_argument("--json", type=Path, default=None, help="write the groups' numbers here")
    parser.add_argument(
        "--report",
        type=Path,
        default=None,
        metavar="DIR",
        help="write the paper's Table I (table1.md) and Fig. 7a-c (fig7*.png) from these runs into DIR",
    )
    parser.add_argument(
        "--policy-labels",
        type=Path,
        default=None,
        metavar="DIR",
        help="label as avoidable, into DIR, the scenarios the oracle found no way through and a scored run solves",
    )
    parser.add_argument(
        "--relabel",
        action="store_true",
        help="recompute every score's oracle split under the labels as they are now (no replay)",
    )
    parser.add_argument(
        "--rescore",
        choices=BENCHMARKS,
        default=None,
        metavar="VERSION",
        help="score and report the runs on this benchmark version instead of the ones they trained on "
        "(each run's VERSION-rescore-sS-nN.json; no retraining)",
    )
    return parser


def scored_runs(args: Any, episodes: int) -> list[RunRecord]:
    """The runs the command line selects, after the scoring and labelling it asks for."""
    where = parse_where(args.where)
    runs = select(load_runs(args.root, args.eval_seed, episodes, args.rescore), where)
    one_benchmark(runs, args.rescore)
    if args.evaluate is not None:
        for r in runs:
            if r.test is None and not r.finished:
                print(
                    f"not scoring {r.name}: still training ({r.episodes} of {r.settings['episodes']} episodes)",
                    file=sys.stderr,
                )
            elif r.test is None:
                evaluate_run(r, episodes, args.eval_seed, args.threads, args.rescore)
        runs = select(load_runs(args.root, args.eval_seed, episodes, args.rescore), where)
    if args.policy_labels is not None:
        written = prove_labels(runs, episodes, args.eval_seed, args.policy_labels, args.threads, args.rescore)
        print(f"policy labels: {written}")
    if args.relabel:
        relabel(runs, episodes, args.eval_seed, args.rescore)
        runs = select(load_runs(args.root, args.eval_seed, episodes, args.rescore), where)
    return runs


def _main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    episodes = args.evaluate if args.evaluate is not None else args.episodes
    if episodes < 1:
        parser.error(f"the test scenarios must be at least 1, got {episodes}")
    runs = scored_runs(args, episodes)
    groups = group_runs(runs, args.by)
    summaries = summarize_groups(groups)
    print(table(summaries))
    if args.plot is not None:
        from qcsac.study.figure import plot_curves

        plot_curves(groups, args.plot, args.title)
        print(f"figure: {args.plot}")
    if args.report is not None:
        from qcsac.study.report import write_report

        for path in write_report(runs, args.report, one_benchmark(runs, args.rescore)):
            print(f"report: {path}")
    if args.json is not None:
        report = {
            "root": str(args.root),
            "eval_seed": args.eval_seed,
            "test_episodes": episodes,
            "groups": [s.to_dict() for s in summaries],
        }
        write_json(args.json, report)
    return 0


def main(argv: list[str] | None = None) -> int:
    """Entry point: user mistakes are one line on stderr and exit status 2."""
    return run(_main, argv, "python -m qcsac.study")


if __name__ == "__main__":
    sys.exit(main())
