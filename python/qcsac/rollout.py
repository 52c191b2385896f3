"""The reference drivers' outcome table: what the benchmark does with no learning.

``python -m qcsac.rollout --episodes 200 --seed 0`` runs the zero-input and the
uniform random driver for that many episodes each (env i of one ``BatchSim`` plays
episode i) and prints how the episodes ended. With no input every episode fails: of 200
(seed 0) 60% spin or leave the road and 40% collide first (docs/benchmark.md, scenario,
measures 1,000: 58%/42%), so a learner has something to fix. ``--gif-dir`` also
records one episode of each driver.
"""

from __future__ import annotations

import sys
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from qcsac._cli import Parser, add_benchmark, run
from qcsac._io import write_json
from qcsac.drivers import POLICY_NAMES, named_policy
from qcsac.recording import record_episode
from qcsac.sim import DEFAULT_BENCHMARK, BatchSim, FirstEpisodes, Outcome, Policy, check_num_envs, rules

PROG = "python -m qcsac.rollout"


@dataclass
class Table:
    """How one driver's episodes ended (every ending of the benchmark version played)."""

    episodes: int
    steps: int
    success_rate: float
    mean_return: float
    outcomes: dict[str, int] = field(default_factory=dict)


def run_policy(
    policy: Policy,
    episodes: int,
    seed: int,
    config: dict[str, Any] | None = None,
    benchmark: str = DEFAULT_BENCHMARK,
) -> Table:
    """Plays ``episodes`` episodes of ``policy``, one per env, until each has ended once."""
    sim = BatchSim(episodes, seed=seed, config=config, benchmark=benchmark)
    played = FirstEpisodes(sim, sim.reset(seed=seed), lambda obs, _: policy(obs)).play()
    counts = {o.label: int((played.outcome == o).sum()) for o in rules(benchmark).endings}
    return Table(
        episodes=episodes,
        steps=int(played.steps.sum()),
        success_rate=counts[Outcome.SUCCESS.label] / episodes,
        mean_return=float(played.returns.mean()),
        outcomes=counts,
    )


def format_tables(tables: dict[str, Table]) -> str:
    """The tables as aligned text, one row per driver."""
    endings = list(next(iter(tables.values())).outcomes) if tables else []
    columns = ["episodes", *endings, "success_rate", "mean_return", "mean_steps"]
    rows = [["driver", *columns]]
    for name, t in tables.items():
        counts = [str(t.outcomes[o]) for o in endings]
        rows.append(
            [
                name,
                str(t.episodes),
                *counts,
                f"{t.success_rate:.3f}",
                f"{t.mean_return:.1f}",
                f"{t.steps / t.episodes:.1f}",
            ]
        )
    widths = [max(len(r[c]) for r in rows) for c in range(len(rows[0]))]
    return "\n".join("  ".join(cell.rjust(w) for cell, w in zip(row, widths)) for row in rows)


def _main(argv: list[str] | None = None) -> int:
    parser = Parser(prog=PROG, description=__doc__)
    parser.add_argument("--episodes", type=int, default=200, help="episodes per driver")
    parser.add_argument("--seed", type=int, default=0, help="seed of the scenarios and the random driver")
    parser.add_argument("--json", type=Path, help="write {driver: table} here")
    parser.add_argument("--gif-dir", type=Path, help="record one episode of each driver here as GIF")
    add_benchmark(parser)
    args = parser.parse_args(argv)
    if args.episodes < 1:
        parser.error("--episodes must be at least 1")
    check_num_envs(args.episodes, "--episodes")  # one env per episode
    tables = {
        name: run_policy(named_policy(name, args.seed), args.episodes, args.seed, benchmark=args.benchmark)
        for name in POLICY_NAMES
    }
    print(format_tables(tables))
    if args.json:
        write_json(args.json, {n: asdict(t) for n, t in tables.items()})
    if args.gif_dir:
        for name in POLICY_NAMES:
            episode = record_episode(
                named_policy(name, args.seed), args.gif_dir / f"{name}.gif", seed=args.seed, benchmark=args.benchmark
            )
            print(f"{name}: one episode ({episode.outcome}, {episode.steps} steps) -> {episode.path}")
    return 0


def main(argv: list[str] | None = None) -> int:
    """Entry point: the outcome table of the reference drivers; one-line errors (exit 2), Ctrl-C 130."""
    return run(_main, argv, PROG)


if __name__ == "__main__":
    sys.exit(main())
