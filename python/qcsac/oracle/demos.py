"""``python -m qcsac.oracle.demos``: mature demonstrations, the oracle's succeeding courses.

The built-in demonstrations are immature by design (a scripted driver with a human's
imperfections: 12% of its episodes succeed). These are the opposite end: every episode
succeeds. The oracle (the bank of manoeuvres, then CEM, as it labels the test set) is run
on the demonstrator's own scenario stream of ``--seed`` (episode e: the scenario env e of
``BatchSim(n, seed)`` starts with, as ``qcsac.demos`` draws them, never the test set's),
in stream order until ``--episodes`` of them are found avoidable; each one's succeeding
action sequence is played back in its scenario and recorded in the demonstration format.
The scenarios the oracle could not solve are skipped and counted in the provenance.

    python -m qcsac.oracle.demos --episodes 200 --seed 0 --out runs/oracle-demos-200.npz
"""

from __future__ import annotations

import json
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from qcsac._cli import Parser, add_benchmark, add_threads, run
from qcsac._io import write_json
from qcsac.demos import DemoDataset, save
from qcsac.demos.dataset import from_episodes
from qcsac.demos.generate import record_first_episodes, versions
from qcsac.demos.storage import target_problem, written
from qcsac.oracle.cem import CemSettings
from qcsac.oracle.labels import Label, Progress, budget, label_scenarios, stderr_progress
from qcsac.sim import DEFAULT_BENCHMARK, Act, BatchSim, Outcome, benchmark_entry, full_config

PROG = "python -m qcsac.oracle.demos"
CHUNK = 64
"""Most scenarios labelled at a time: the search stops once enough are found."""


def _play_back(labels: list[Label]) -> Callable[[BatchSim, NDArray[np.float32]], Act]:
    """A driver that plays each label's action sequence open-loop (zeros once it is spent)."""
    length = max(len(label.actions) for label in labels if label.actions is not None)
    plan = np.zeros((length, len(labels), 2), dtype=np.float32)
    for k, label in enumerate(labels):
        assert label.actions is not None
        plan[: len(label.actions), k] = label.actions

    def driver(_sim: BatchSim, _obs: NDArray[np.float32]) -> Act:
        return lambda _o, t: plan[t] if t < length else np.zeros_like(plan[0])

    return driver


def oracle_demos(
    episodes: int,
    seed: int,
    config: dict[str, Any] | None = None,
    cem_settings: CemSettings | None = None,
    threads: int | None = None,
    say: Progress | None = None,
    max_candidates: int | None = None,
    benchmark: str = DEFAULT_BENCHMARK,
) -> DemoDataset:
    """``episodes`` succeeding oracle episodes on the scenario stream of ``seed``, under
    version ``benchmark``'s rules."""
    if episodes < 1:
        raise ValueError(f"episodes must be at least 1, got {episodes}")
    say = say or (lambda _: None)
    settings = cem_settings or CemSettings()
    limit = max_candidates or 4 * episodes + CHUNK
    stream = BatchSim(limit, seed=seed, config=config, threads=1).scenarios()
    found: list[tuple[int, Label]] = []
    labelled = 0
    while len(found) < episodes and labelled < limit:
        wanted = max(8, 2 * (episodes - len(found)))  # about twice what is still needed: most are avoidable
        chunk = stream[labelled : labelled + min(CHUNK, wanted)]
        labels = label_scenarios(chunk, config, seed, settings, threads, say, benchmark=benchmark).labels
        found += [(labelled + label.episode, label) for label in labels if label.avoidable]
        labelled += len(chunk)
        say(f"oracle demos: {min(len(found), episodes)} of {episodes} found in {labelled} scenarios")
    if len(found) < episodes:
        raise ValueError(
            f"the oracle solved {len(found)} of the first {limit} scenarios, fewer than --episodes {episodes}"
        )
    found = found[:episodes]
    kept = [label for _, label in found]
    scenarios = [label.scenario for label in kept]
    recorded = record_first_episodes(scenarios, _play_back(kept), config, threads, benchmark=benchmark)
    for (index, _), episode in zip(found, recorded):
        if episode.outcome != Outcome.SUCCESS.label:  # the labels replay bit for bit: this cannot drift
            raise RuntimeError(f"scenario {index}: its oracle actions replay to {episode.outcome}")
    last = found[-1][0]
    provenance = {
        "source": "oracle",
        **benchmark_entry(benchmark),
        "seed": seed,
        "episodes": episodes,
        "scenario_indices": [index for index, _ in found],
        "scenarios_searched": last + 1,
        "not_found": last + 1 - episodes,
        "methods": {m: sum(label.method == m for label in kept) for m in ("bank", "cem")},
        "oracle_budget": budget(settings),
        "config_overrides": config or {},
        "config": full_config(config),
        "versions": versions(),
    }
    return from_episodes(recorded, provenance)


def _main(argv: list[str] | None = None) -> int:
    parser = Parser(prog=PROG, description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--episodes", type=int, default=200, help="succeeding episodes to record (default 200)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the scenario stream, as qcsac.demos' (default 0)")
    parser.add_argument("--out", type=Path, required=True, help="demonstration file to write (.npz)")
    parser.add_argument("--force", action="store_true", help="replace an existing --out file (default: refuse)")
    add_threads(parser, "simulator")
    parser.add_argument("--json", type=Path, help="write the summary JSON here")
    add_benchmark(parser)
    args = parser.parse_args(argv)
    if args.episodes < 1:
        parser.error(f"--episodes must be at least 1, got {args.episodes}")
    if args.seed < 0:
        parser.error(f"--seed must be at least 0, got {args.seed}")
    if (problem := target_problem(args.out, args.force)) is not None:
        parser.error(problem)
    dataset = oracle_demos(
        args.episodes, args.seed, threads=args.threads, say=stderr_progress, benchmark=args.benchmark
    )
    save(args.out, dataset)
    source = dataset.settings
    summary = written(dataset, args.out) | {k: source[k] for k in ("scenarios_searched", "not_found", "methods")}
    if args.json is not None:
        write_json(args.json, summary)
    print(json.dumps(summary, indent=2))
    return 0


def main(argv: list[str] | None = None) -> int:
    """Entry point: one-line errors (exit 2), Ctrl-C 130."""
    return run(_main, argv, PROG)


if __name__ == "__main__":
    sys.exit(main())
