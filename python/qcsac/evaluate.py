"""``python -m qcsac.evaluate CHECKPOINT --episodes 500 --seed S``: the paper's Table I row.

Deterministic (mean) actions on random test scenarios whose seeds are disjoint from
training's; prints success rate, successes and failures, and each failure outcome.
With the avoidability oracle's labels of the same scenarios (``--oracle PATH``, or
found in the cache that ``python -m qcsac.oracle`` fills) it adds the success rate
among the avoidable scenarios and splits each failure into avoidable and not found.
``--video DIR`` records some of the evaluated episodes, successes and failures. A policy
is scored on the benchmark version it was trained on unless ``--benchmark`` says otherwise.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

from qcsac._cli import (
    Parser,
    UsageError,
    add_benchmark,
    add_eval_seed,
    add_policy,
    add_threads,
    chosen_policy,
    json_object,
    run,
)
from qcsac._io import write_json
from qcsac.oracle.labels import labels_for
from qcsac.policy import load_policy, scoring_benchmark, trained_benchmark
from qcsac.recording import FORMATS
from qcsac.scoring import TEST_EPISODES, evaluation_scenarios, score, test_sim_seed
from qcsac.sim import Outcome, check_num_envs, rules


def table(name: str, summary: dict[str, Any]) -> str:
    """The Table I row as an aligned Markdown table (header, rule, row): the failure columns of
    the score's benchmark version."""
    failures = rules(summary["benchmark"]).failure_labels
    head = ["policy", "success rate", "success", "fail", *failures]
    o = summary["outcomes"]
    row = [name, f"{100 * summary['success_rate']:.1f}%", str(summary["success"]), str(summary["fail"])]
    row += [str(o[f]) for f in failures]
    width = [max(len(h), len(r)) for h, r in zip(head, row)]
    lines = [
        "| " + " | ".join(h.ljust(w) if i == 0 else h.rjust(w) for i, (h, w) in enumerate(zip(head, width))) + " |",
        "|" + "|".join(("-" * (w + 1) + ":") if i else ("-" * (w + 2)) for i, w in enumerate(width)) + "|",
        "| " + " | ".join(r.ljust(w) if i == 0 else r.rjust(w) for i, (r, w) in enumerate(zip(row, width))) + " |",
    ]
    return "\n".join(lines)


def pick_videos(outcomes: list[Outcome], count: int) -> list[int]:
    """Up to ``count`` test episodes to record: failures and successes alternately, in episode order."""
    failures = [k for k, o in enumerate(outcomes) if o is not Outcome.SUCCESS]
    successes = [k for k, o in enumerate(outcomes) if o is Outcome.SUCCESS]
    picked: list[int] = []
    while len(picked) < count and (failures or successes):
        for pool in (failures, successes):
            if pool and len(picked) < count:
                picked.append(pool.pop(0))
    return sorted(picked)


def record_videos(
    policy: Any, picked: list[int], seed: int, config: dict[str, Any] | None, out: Path, fmt: str, benchmark: str
) -> list[Path]:
    """Records the picked test episodes (pinned to their scenarios, so they replay exactly)."""
    from qcsac.recording import check_format, record_episodes

    scenarios = evaluation_scenarios(max(picked) + 1, seed, config)
    paths = record_episodes(
        policy,
        out,
        seed=test_sim_seed(seed),
        episodes=len(picked),
        config=config,
        scenarios=[scenarios[k] for k in picked],
        fmt=check_format(fmt),
        benchmark=benchmark,
    )
    named = []
    for k, path in zip(picked, paths):
        target = path.with_name(path.name.replace(f"episode-{picked.index(k):03d}-", f"test-{k:04d}-", 1))
        named.append(path.rename(target))
    return named


def _main(argv: list[str] | None = None) -> int:
    parser = Parser(prog="python -m qcsac.evaluate", description=__doc__.splitlines()[0])
    add_policy(parser, "the policy to score: a run directory, policy.pt, checkpoint.pt or an SB3 model zip")
    parser.add_argument("--episodes", type=int, default=TEST_EPISODES, help=f"test episodes (default: {TEST_EPISODES})")
    add_eval_seed(parser)
    parser.add_argument("--config", type=json_object, default=None, help="simulator overrides as JSON")
    add_benchmark(parser, unset="the version the policy was trained on")
    parser.add_argument(
        "--oracle",
        type=Path,
        default=None,
        help="oracle label file covering these scenarios (default: the cached or packaged labels, if any)",
    )
    parser.add_argument("--no-oracle", action="store_true", help="do not look for oracle labels")
    add_threads(parser, "simulator")
    parser.add_argument("--video", type=Path, default=None, help="record some evaluated episodes in this folder")
    parser.add_argument("--video-episodes", type=int, default=6, help="how many, failures and successes (default: 6)")
    parser.add_argument(
        "--video-format",
        choices=FORMATS,
        default="gif",
        help="video format (default: gif, as render's; mp4 needs ffmpeg)",
    )
    parser.add_argument("--json", type=Path, default=None, help="write the summary here")
    args = parser.parse_args(argv)
    args.checkpoint = Path(chosen_policy(parser, args))
    if args.episodes < 1:
        parser.error(f"--episodes must be at least 1, got {args.episodes}")
    check_num_envs(args.episodes, "--episodes")  # one env per test episode
    if args.video_episodes < 1:
        parser.error(f"--video-episodes must be at least 1, got {args.video_episodes}")
    if args.video is not None and args.video.exists() and any(args.video.iterdir()):
        raise UsageError(f"--video {args.video} is not empty; videos are never written over others")
    if args.video is not None:
        from qcsac.recording import check_format

        check_format(args.video_format)
    policy = load_policy(args.checkpoint)
    trained = trained_benchmark(args.checkpoint)
    benchmark = scoring_benchmark(args.checkpoint, args.benchmark, trained)
    labels = (
        None
        if args.no_oracle
        else labels_for(args.oracle, args.episodes, args.eval_seed, args.config, benchmark=benchmark)
    )
    summary, outcomes = score(
        policy, args.checkpoint, args.episodes, args.eval_seed, args.config, args.threads, labels, benchmark=benchmark
    )
    if trained is not None and trained != benchmark:
        summary["trained_benchmark"] = trained  # a re-score: the policy learnt another version's rules
    if "oracle" not in summary and not args.no_oracle:
        print(
            f"oracle: no labels of these {args.episodes} scenarios (evaluation seed {args.eval_seed}, benchmark "
            f"{benchmark}, this config); python -m qcsac.oracle --episodes {args.episodes} --seed {args.eval_seed} "
            f"--benchmark {benchmark} makes them",
            file=sys.stderr,
        )
    print(table(str(args.checkpoint), summary))
    if "oracle" in summary:
        split = summary["oracle"]
        by = split["failures"]
        print(
            f"oracle: {split['avoidable']}/{args.episodes} avoidable; success among them "
            f"{100 * split['success_among_avoidable']:.1f}%; failures avoidable / not found: "
            + ", ".join(f"{f} {by[f]['avoidable']}/{by[f]['not_found']}" for f in rules(benchmark).failure_labels)
        )
    if args.video is not None:
        picked = pick_videos(outcomes, args.video_episodes)
        summary["videos"] = [
            str(p)
            for p in record_videos(
                policy, picked, args.eval_seed, args.config, args.video, args.video_format, benchmark
            )
        ]
        print(f"videos: {len(picked)} episodes in {args.video}")
    if args.json is not None:
        write_json(args.json, summary)
    return 0


def main(argv: list[str] | None = None) -> int:
    """Entry point: user mistakes are one line on stderr and exit status 2 (``--debug`` shows the traceback)."""
    return run(_main, argv, "python -m qcsac.evaluate")


if __name__ == "__main__":
    sys.exit(main())
