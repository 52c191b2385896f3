"""``python -m qcsac.oracle --episodes 500 --seed 0 --json PATH``: which test scenarios are avoidable.

Labels test episodes 0 … N − 1 of ``qcsac.evaluate --seed S`` (the same scenarios, by
construction) avoidable, with the actions that succeed, or not found within the
stated budget, under the rules of ``--benchmark`` (v3 unless told; v2's labels of the
default test set ship with the package). Labels are cached by (version, config, seed,
count, budget); a cached set is reused unless ``--recompute``.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

from qcsac._cli import Parser, add_benchmark, add_eval_seed, add_threads, json_object, run
from qcsac._io import write_json
from qcsac.oracle.cem import CemSettings
from qcsac.oracle.labels import label_test_scenarios, stderr_progress
from qcsac.scoring import TEST_EPISODES
from qcsac.sim import full_config


def _main(argv: list[str] | None = None) -> int:
    parser = Parser(prog="python -m qcsac.oracle", description=__doc__.splitlines()[0])
    parser.add_argument(
        "--episodes", type=int, default=TEST_EPISODES, help=f"test episodes to label (default: {TEST_EPISODES})"
    )
    add_eval_seed(parser, "the test set to label, as qcsac.evaluate's")
    parser.add_argument("--config", type=json_object, default=None, help="simulator overrides as JSON")
    add_benchmark(parser)
    add_threads(parser, "simulator")
    parser.add_argument(
        "--cem-candidates",
        type=int,
        default=CemSettings.candidates,
        help=f"CEM candidates per scenario and iteration (default: {CemSettings.candidates})",
    )
    parser.add_argument(
        "--cem-iterations",
        type=int,
        default=CemSettings.iterations,
        help=f"CEM iterations per scenario (default: {CemSettings.iterations})",
    )
    parser.add_argument("--recompute", action="store_true", help="ignore cached labels")
    parser.add_argument("--out", type=Path, default=None, help="also write the label file here")
    parser.add_argument("--json", type=Path, default=None, help="write the summary here")
    args = parser.parse_args(argv)
    if args.episodes < 1:
        parser.error(f"--episodes must be at least 1, got {args.episodes}")
    if args.cem_candidates < 2 or args.cem_iterations < 0:
        parser.error("--cem-candidates must be >= 2 and --cem-iterations >= 0")
    settings = CemSettings(candidates=args.cem_candidates, iterations=args.cem_iterations)
    full_config(args.config)  # an invalid setting fails here, before any work
    labels, path = label_test_scenarios(
        args.episodes,
        args.eval_seed,
        args.config,
        settings,
        args.threads,
        stderr_progress,
        use_cache=not args.recompute,
        benchmark=args.benchmark,
    )
    summary: dict[str, Any] = labels.summary() | {
        "benchmark": args.benchmark,
        "seed": args.eval_seed,
        "timing_s": labels.timing,
        "labels": str(path),
        "budget": labels.budget,
    }
    print(
        f"{summary['avoidable']}/{summary['episodes']} avoidable ({100 * summary['avoidable_fraction']:.1f}%): "
        f"{summary['by_method']['bank']} by the bank, {summary['by_method']['cem']} by CEM; "
        f"{summary['not_found']} not found; {labels.timing.get('total', 0.0):.0f} s; labels in {path}"
    )
    if args.out is not None:
        labels.save(args.out)
    if args.json is not None:
        write_json(args.json, summary)
    return 0


def main(argv: list[str] | None = None) -> int:
    """Entry point: user mistakes are one line on stderr and exit status 2 (``--debug`` shows the traceback)."""
    return run(_main, argv, "python -m qcsac.oracle")


if __name__ == "__main__":
    sys.exit(main())
