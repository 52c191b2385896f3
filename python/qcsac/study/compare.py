"""``python -m qcsac.study.compare``: arms of an experiment against its control, on the
test scenarios every run was scored on (docs/studies.md, Comparing arms).

    python -m qcsac.study.compare --arm "SB3's SAC" runs/x/sb3-sac-s0 runs/x/sb3-sac-s1 runs/x/sb3-sac-s2 \\
        --arm ours runs/x/sac-s0-8c1e0b runs/x/sac-s1-8c1e0b runs/x/sac-s2-8c1e0b --control ours

Each run folder is a ``qcsac.train`` run or any folder with a scored policy (an SB3 model's,
scored by ``qcsac.evaluate DIR/model.zip --json DIR/test-eval-s0-n500.json``); its score is
the file :func:`~qcsac.run_folder.score_file_name` names. Per arm: every run's test success,
their mean and interquartile mean with rliable's interval over runs; against the control:
rliable's probability of improvement over runs and the per-scenario paired test
(:func:`~qcsac.study.stats.paired_over_scenarios`: the scenarios are the same for every run,
so pairing them has the power that three to five runs lack). With ``--held-out FIRST LAST``,
also how fast each arm learned (:mod:`qcsac.study.learning`: each run's first training
success and its mean held-out success over those training episodes, the arm's difference
from the control with Welch's interval over runs). Scores of other scenarios,
another benchmark version or a policy trained on since are refused, naming the file.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from qcsac._cli import Parser, UsageError, add_eval_seed, run
from qcsac._io import file_digest, write_json
from qcsac.run_folder import POLICY, read_json, score_file_name
from qcsac.scoring import TEST_EPISODES
from qcsac.sim import BENCHMARKS, recorded_benchmark
from qcsac.study import learning, report
from qcsac.study.stats import MIN_RUNS, improvement_probability, iqm_interval, paired_over_scenarios

PROG = "python -m qcsac.study.compare"
SB3_MODEL = "model.zip"
SAME_SCENARIOS = ("eval_seed", "episodes", "config_digest")
"""What every compared score must share, with the benchmark version: the same test scenarios of the same simulator."""


@dataclass(frozen=True)
class Arm:
    """One condition's runs: each run's per-scenario success, (runs, scenarios)."""

    name: str
    runs: tuple[Path, ...]
    won: np.ndarray

    @property
    def rates(self) -> list[float]:
        """Each run's test success rate."""
        return [float(x) for x in self.won.mean(axis=1)]


def _policy_file(folder: Path) -> Path | None:
    for name in (POLICY, SB3_MODEL):
        if (folder / name).exists():
            return folder / name
    return None


def read_score(folder: Path, eval_seed: int, episodes: int, rescore: str | None) -> dict[str, Any]:
    """The run's test score, checked to be of the policy the folder holds now."""
    path = folder / score_file_name(eval_seed, episodes, rescore)
    if not path.exists():
        raise UsageError(f"{folder}: no score {path.name}; score it first (qcsac.study --evaluate, or qcsac.evaluate)")
    score = read_json(path)
    if not isinstance(score, dict) or len(score.get("episode_outcomes", ())) != episodes:
        raise UsageError(f"{path}: not a score of {episodes} episodes with per-episode outcomes")
    policy = _policy_file(folder)
    if policy is not None and score.get("policy_sha256") not in (None, file_digest(policy)):
        raise UsageError(f"{path}: scores other weights than {policy} (trained on since?); score it again")
    return score


def load_arm(
    name: str, folders: list[Path], eval_seed: int, episodes: int, rescore: str | None
) -> tuple[Arm, list[dict[str, Any]]]:
    """An arm and its runs' scores."""
    scores = [read_score(f, eval_seed, episodes, rescore) for f in folders]
    won = np.array([report.won(s) for s in scores], dtype=float)
    return Arm(name, tuple(folders), won), scores


def _scenarios(score: dict[str, Any]) -> tuple[Any, ...]:
    return (recorded_benchmark(score), *(score.get(k) for k in SAME_SCENARIOS))


def check_same_scenarios(scored: dict[Path, dict[str, Any]]) -> str:
    """The one benchmark version of all the scores; a :class:`UsageError` naming the first that differs."""
    first_path, first = next(iter(scored.items()))
    for path, score in scored.items():
        if _scenarios(score) != _scenarios(first):
            fields = ("benchmark", *SAME_SCENARIOS)
            pairs = zip(fields, _scenarios(score), _scenarios(first))
            differs = [f"{f} {a} vs {b}" for f, a, b in pairs if a != b]
            raise UsageError(f"{path} and {first_path} were scored on different test scenarios ({'; '.join(differs)})")
    return recorded_benchmark(first)


def compare(arms: list[Arm], control: str, held_out: tuple[int, int] | None = None) -> list[dict[str, Any]]:
    """Each arm's numbers, and against the control arm (none for the control itself) its
    probability of improvement (three or more runs a side) and the paired test; given a
    ``held_out`` window of training episodes, also each arm's learning speed over it."""
    base = next(a for a in arms if a.name == control)
    base_held: list[float] = []  # the control's per-run held-out success over the window, where it has one
    if held_out is not None:
        base_held = [x for x in (learning.held_out(f, held_out) for f in base.runs) if x is not None]
    rows = []
    for arm in arms:
        rates = arm.rates
        row: dict[str, Any] = {
            "arm": arm.name,
            "runs": [str(p) for p in arm.runs],
            "success_per_run": rates,
            "mean": float(np.mean(rates)),
            "iqm": iqm_interval(rates) if len(rates) >= MIN_RUNS else None,
        }
        if arm is not base:
            enough = min(len(rates), len(base.rates)) >= MIN_RUNS
            row["against"] = control
            row["improvement"] = improvement_probability(rates, base.rates) if enough else None
            row["paired"] = paired_over_scenarios(arm.won, base.won)
        if held_out is not None:
            row["learning"] = learning.arm_learning(arm.runs, held_out, None if arm is base else base_held)
        rows.append(row)
    return rows


def percent(x: float) -> str:
    """A rate as a table cell: 0.498 → "49.8%"."""
    return f"{100 * x:.1f}%"


def with_interval(point: float, ci: list[float], scale: float = 100.0, digits: int = 1, signed: bool = False) -> str:
    """A figure and its interval as a table cell: "+2.2 [+0.8, +3.7]"."""
    f = f"{{:{'+' if signed else ''}.{digits}f}}"
    return f"{f.format(scale * point)} [{f.format(scale * ci[0])}, {f.format(scale * ci[1])}]"


def markdown(rows: list[dict[str, Any]]) -> str:
    """The comparison as a Markdown table (success in %, the paired difference in points)."""
    head = ["arm", "runs", "test success per run", "mean", "IQM [95% CI over runs]", "P(arm > control) [95% CI]",
            "paired Δ vs control, points [95% CI over scenarios]", "scenarios won / lost", "sign test p"]  # fmt: skip
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        iqm = "–" if r["iqm"] is None else with_interval(r["iqm"]["iqm"], r["iqm"]["ci95"])
        paired, imp = r.get("paired"), r.get("improvement")
        cells = [
            r["arm"],
            str(len(r["runs"])),
            " ".join(percent(x) for x in r["success_per_run"]),
            percent(r["mean"]),
            iqm,
            "–" if imp is None else with_interval(imp["probability"], imp["ci95"], 1.0, 2),
            "(control)" if paired is None else with_interval(paired["difference"], paired["ci95"], signed=True),
            "–" if paired is None else f"{paired['wins']} / {paired['losses']}",
            "–" if paired is None else f"{paired['sign_test_p']:.2g}",
        ]
        lines.append("| " + " | ".join(cells) + " |")
    note = "\nWith three runs the IQM trims none: it is their mean, and its interval cannot reach past their range.\n"
    return "\n".join(lines) + "\n" + (note if any(len(r["runs"]) == MIN_RUNS for r in rows) else "")


def _main(argv: list[str] | None = None) -> int:
    parser = Parser(prog=PROG, description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--arm", nargs="+", action="append", required=True, metavar=("NAME", "RUN"),
                        help="an arm's name, then its run folders (give --arm once per arm)")  # fmt: skip
    parser.add_argument("--control", required=True, help="the arm the others are compared with")
    add_eval_seed(parser, "the test scenarios of the scores")
    parser.add_argument("--episodes", type=int, default=TEST_EPISODES, help=f"test scenarios (default {TEST_EPISODES})")
    parser.add_argument("--rescore", choices=BENCHMARKS, help="compare the runs' re-scores on this version instead")
    parser.add_argument("--held-out", type=int, nargs=2, metavar=("FIRST", "LAST"),
                        help="also report learning speed: first training success, mean held-out success over these "
                        "training episodes (both included)")  # fmt: skip
    parser.add_argument("--json", type=Path, help="also write the numbers here (never over a file)")
    args = parser.parse_args(argv)
    if args.held_out is not None and not 0 <= args.held_out[0] <= args.held_out[1]:
        parser.error(f"--held-out {args.held_out[0]} {args.held_out[1]}: FIRST must be at least 0 and at most LAST")
    names = [a[0] for a in args.arm]
    if any(len(a) < 2 for a in args.arm):
        parser.error("each --arm takes a name and at least one run folder")
    if len(set(names)) != len(names):
        parser.error(f"arm names must differ: {', '.join(names)}")
    if args.control not in names:
        parser.error(f"--control {args.control!r} is none of the arms ({', '.join(names)})")
    if args.json is not None and args.json.exists():
        raise UsageError(f"--json {args.json} exists; results are never written over")
    seen: dict[Path, str] = {}
    for name, *folders in args.arm:
        for folder in folders:
            key = Path(folder).resolve()
            if key in seen:
                raise UsageError(f"{folder} is given twice (in arm {seen[key]!r} and {name!r}): a run counts once")
            seen[key] = name
    arms: list[Arm] = []
    scored: dict[Path, dict[str, Any]] = {}
    for name, *folders in args.arm:
        arm, scores = load_arm(name, [Path(f) for f in folders], args.eval_seed, args.episodes, args.rescore)
        arms.append(arm)
        scored |= dict(zip(arm.runs, scores))
    benchmark = check_same_scenarios(scored)
    window = None if args.held_out is None else (args.held_out[0], args.held_out[1])
    rows = compare(arms, args.control, window)
    print(f"benchmark {benchmark}, {args.episodes} test scenarios of evaluation seed {args.eval_seed}")
    print(markdown(rows), end="")
    if window is not None:
        print("\nHow fast each arm learned (its training runs' own files):\n")
        print(learning.markdown(rows), end="")
    if args.json is not None:
        write_json(args.json, {"benchmark": benchmark, "eval_seed": args.eval_seed, "episodes": args.episodes,
                               "control": args.control, "arms": rows})  # fmt: skip
    return 0


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``python -m qcsac.study.compare``."""
    return run(_main, argv, PROG)


if __name__ == "__main__":
    raise SystemExit(main())
