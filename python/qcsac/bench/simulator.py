"""Throughput from Python: one gymnasium env, and ``BatchSim`` at 1, 64, 256, 1,024 envs.

``python -m qcsac.bench [--seconds S] [--rounds R] [--threads N ...] [--simd-ab]
[--json PATH] [--compare RUST_JSON]`` measures env-steps per second under uniformly
random actions (so episodes end and autoreset as in exploration), the same workload as
``cargo bench -p vehicle_sim --bench throughput``, and measures it honestly on a shared
machine:

- the cases run interleaved in rounds (each round in a rotated order) and are reported
  as medians over the rounds with their min and max;
- every measurement records the contention: the CPU other processes used (``/proc/stat``
  minus our threads' run time) and the share of time our threads waited for a core
  (``/proc/self/task/*/schedstat``), and the rate per second of our own CPU time;
- with 2 or more threads, two independent processes of 128 envs on one thread each run
  beside ``BatchSim(256, threads=2)`` (the same work);
- ``--simd-ab`` adds ``BatchSim(256, threads=1)`` with the tire model's vector path
  forced off (``VEHICLE_SIM_SIMD=scalar``) and on, each in a child process.

With ``--compare`` it prints each BatchSim rate as a share of the Rust one at the same
envs and threads: the cost of the Python boundary. Targets: the single env at least
20,000 steps/s, BatchSim(256) at least 80% of Rust. When the simulator shares the
machine with training, give it one thread per core it can have to itself (on a 2-core
machine with one training process: ``threads=1``); a synchronous step waits for its
slowest thread, so a thread that shares a core slows the whole batch.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from qcsac._cli import Parser, add_threads
from qcsac._cli import run as run_cli
from qcsac._io import write_json
from qcsac.envs import ENV_ID
from qcsac.sim import ACTION_SIZE, BatchSim

PROG = "python -m qcsac.bench"
BATCH_SIZES = (1, 64, 256, 1024)
_ACTION_SETS = 64
_TICKS_PER_S = 100.0
"""``/proc/stat`` counts in USER_HZ, which Linux fixes at 100."""


def _random_actions(shape: tuple[int, ...], seed: int = 1) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return rng.uniform(-1.0, 1.0, size=(_ACTION_SETS, *shape)).astype(np.float32)


def _cpu_busy_ticks() -> int:
    """Busy ticks of all CPUs so far (user nice system irq softirq steal), 0 off Linux."""
    try:
        fields = [int(f) for f in Path("/proc/stat").read_text().split("\n", 1)[0].split()[1:9]]
    except (OSError, ValueError):
        return 0
    return sum(fields) - fields[3] - fields[4]


def _thread_times() -> dict[int, tuple[int, int]]:
    """(run, wait) nanoseconds of each of our threads, by thread id; empty off Linux."""
    times: dict[int, tuple[int, int]] = {}
    try:
        tasks = list(Path("/proc/self/task").iterdir())
    except OSError:
        return times
    for task in tasks:
        try:
            run, wait = (int(x) for x in (task / "schedstat").read_text().split()[:2])
        except (OSError, ValueError):
            continue
        times[int(task.name)] = (run, wait)
    return times


class Probe:
    """Contention around one measurement: start it, then :meth:`finish`."""

    def __init__(self) -> None:
        self.start = time.perf_counter()
        self.ticks = _cpu_busy_ticks()
        self.threads = _thread_times()

    def finish(self) -> tuple[float, float, float, float]:
        """(seconds, machine busy CPU seconds, our run seconds, our wait seconds)."""
        elapsed = time.perf_counter() - self.start
        busy = (_cpu_busy_ticks() - self.ticks) / _TICKS_PER_S
        run = wait = 0
        for tid, (r, w) in _thread_times().items():
            if tid in self.threads:
                run += r - self.threads[tid][0]
                wait += w - self.threads[tid][1]
        return elapsed, busy, run * 1e-9, wait * 1e-9


@dataclass(frozen=True)
class Case:
    """One configuration: ``processes`` > 1 runs that many children of ``num_envs / processes`` envs."""

    num_envs: int
    threads: int
    processes: int = 1
    simd: str | None = None
    """``VEHICLE_SIM_SIMD`` for a child process (``scalar``, ``avx2``); None: in this process."""

    @property
    def label(self) -> str:
        layout = f"{self.processes} processes x 1 thread" if self.processes > 1 else f"{self.threads} thread(s)"
        return f"{self.num_envs:>5} envs, {layout}" + (f", simd {self.simd} (child)" if self.simd else "")


@dataclass(frozen=True)
class Sample:
    """One timed run: env-steps/s, per second of our CPU, other processes' cores, our wait share."""

    rate: float
    cpu_rate: float
    other_cpu: float
    wait_share: float


class Workload:
    """A warmed-up ``BatchSim`` and its action sets."""

    def __init__(self, num_envs: int, threads: int) -> None:
        self.sim = BatchSim(num_envs, seed=0, threads=threads)
        self.num_envs = num_envs
        self.actions = _random_actions((num_envs, ACTION_SIZE))
        for a in self.actions[:4]:
            self.sim.step(a)

    def run(self, seconds: float) -> tuple[float, float, float, float, float]:
        """(env-steps/s, seconds, machine busy CPU seconds, our run seconds, our wait seconds)."""
        probe = Probe()
        steps = 0
        while time.perf_counter() - probe.start < seconds or steps < 8:
            self.sim.step(self.actions[steps % _ACTION_SETS])
            steps += 1
        elapsed, busy, run, wait = probe.finish()
        return steps * self.num_envs / elapsed, elapsed, busy, run, wait


def _in_process(case: Case, seconds: float) -> Sample:
    rate, elapsed, busy, run, wait = Workload(case.num_envs, case.threads).run(seconds)
    run = max(run, 1e-9)
    return Sample(rate, rate * elapsed / run, max(0.0, (busy - run) / elapsed), wait / (elapsed * case.threads))


def _children(case: Case, seconds: float) -> Sample:
    """Runs ``case.processes`` children together (each waits for "go" once warmed up)."""
    env = dict(os.environ)
    if case.simd:
        env["VEHICLE_SIM_SIMD"] = case.simd
    args = [sys.executable, "-m", "qcsac.bench", "--child", str(case.num_envs // case.processes), str(case.threads)]
    procs = [
        subprocess.Popen([*args, str(seconds)], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, env=env)
        for _ in range(case.processes)
    ]
    for p in procs:
        assert p.stdout is not None and p.stdout.readline().strip() == "ready"
    probe = Probe()
    for p in procs:
        assert p.stdin is not None
        p.stdin.write("go\n")
        p.stdin.flush()
    results = []
    for p in procs:
        assert p.stdout is not None
        results.append(json.loads(p.stdout.readline()))
        p.wait()
    elapsed, busy, _, _ = probe.finish()
    run = max(sum(r["run"] for r in results), 1e-9)
    steps = sum(r["rate"] * r["elapsed"] for r in results)
    return Sample(
        sum(r["rate"] for r in results),
        steps / run,
        max(0.0, (busy - run) / elapsed),
        statistics.mean(r["wait"] / (r["elapsed"] * case.threads) for r in results),
    )


def _child(num_envs: int, threads: int, seconds: float) -> None:
    work = Workload(num_envs, threads)
    print("ready", flush=True)
    sys.stdin.readline()
    rate, elapsed, _, run, wait = work.run(seconds)
    print(json.dumps({"rate": rate, "elapsed": elapsed, "run": run, "wait": wait}), flush=True)


def measure(case: Case, seconds: float) -> Sample:
    """One timed run of ``case`` with its contention."""
    return _children(case, seconds) if case.processes > 1 or case.simd else _in_process(case, seconds)


def gym_rate(seconds: float) -> float:
    """Steps per second of one ``gymnasium.make`` env, wrappers included, resetting on end."""
    env = gym.make(ENV_ID)
    env.reset(seed=0)
    actions = _random_actions((ACTION_SIZE,))
    for a in actions[:4]:
        env.step(a)
    steps = 0
    start = time.perf_counter()
    while time.perf_counter() - start < seconds or steps < 8:
        _, _, terminated, truncated, _ = env.step(actions[steps % _ACTION_SETS])
        if terminated or truncated:
            env.reset()
        steps += 1
    return steps / (time.perf_counter() - start)


def _spread(values: list[float]) -> dict[str, float]:
    return {"median": round(statistics.median(values), 4), "min": round(min(values), 4), "max": round(max(values), 4)}


def run(seconds: float, thread_counts: list[int], rounds: int = 3, simd_ab: bool = False) -> dict[str, Any]:
    """All measurements, interleaved in rounds, as the JSON summary."""
    grid = [Case(n, t) for n in BATCH_SIZES for t in thread_counts]
    extra = []
    if max(thread_counts) >= 2:
        extra.append(Case(256, 1, processes=2))
    if simd_ab:
        extra += [Case(256, 1, simd="scalar"), Case(256, 1, simd="avx2")]
    cases = grid + extra
    samples: dict[Case, list[Sample]] = {c: [] for c in cases}
    for r in range(rounds):
        for k in range(len(cases)):
            case = cases[(k + r) % len(cases)]
            samples[case].append(measure(case, seconds))
    print(f"{'case':<44} {'median/s':>9} {'min':>9} {'max':>9} {'per CPU s':>9} {'other CPU':>9} {'our wait':>8}")
    table = []
    for case in cases:
        s = samples[case]
        rates = [x.rate for x in s]
        per_cpu, other, wait = (
            _spread([x.cpu_rate for x in s]),
            _spread([x.other_cpu for x in s]),
            _spread([x.wait_share for x in s]),
        )
        row: dict[str, Any] = {
            "num_envs": case.num_envs,
            "threads": case.threads,
            "processes": case.processes,
            "simd": case.simd,
            "env_steps_per_s": round(statistics.median(rates), 1),
            "rate": _spread(rates),
            "per_cpu_second": per_cpu,
            "other_cpu_cores": other,
            "sched_wait_share": wait,
        }
        table.append(row)
        print(
            f"{case.label:<44} {row['env_steps_per_s']:>9.0f} {min(rates):>9.0f} {max(rates):>9.0f}"
            f" {per_cpu['median']:>9.0f} {other['median']:>8.2f}c {100 * wait['median']:>7.1f}%"
        )

    def ratio(a: Case, b: Case) -> dict[str, float]:
        return _spread([x.rate / y.rate for x, y in zip(samples[a], samples[b], strict=True)])

    ratios: dict[str, dict[str, float]] = {}
    if Case(256, 2) in samples and Case(256, 1, processes=2) in samples:
        ratios["two_threads_over_two_processes"] = ratio(Case(256, 2), Case(256, 1, processes=2))
    if simd_ab:
        ratios["simd_over_scalar_1_thread"] = ratio(Case(256, 1, simd="avx2"), Case(256, 1, simd="scalar"))
    for name, value in ratios.items():
        print(f"{name}: median {value['median']:.3f} (min {value['min']:.3f}, max {value['max']:.3f})")
    single = gym_rate(seconds)
    print(f"gymnasium env ({ENV_ID}): {single:.0f} steps/s")
    return {
        "sim": [{k: r[k] for k in ("num_envs", "threads", "env_steps_per_s")} for r in table[: len(grid)]],
        "cases": table,
        "ratios": ratios,
        "gym_env": {"id": ENV_ID, "env_steps_per_s": round(single, 1)},
        "machine": {
            "cpus": os.cpu_count(),
            "python": platform.python_version(),
            "platform": platform.platform(),
        },
        "seconds_per_case": seconds,
        "rounds": rounds,
    }


def rust_rates(rust_json: Path) -> dict[tuple[int, int], float]:
    """The Rust benchmark's single-process rates by (num_envs, threads), read before anything
    is measured: a file that is not one is a one-line error naming it."""
    try:
        rows = json.loads(rust_json.read_text())["sim"]
        return {(r["num_envs"], r["threads"]): float(r["env_steps_per_s"]) for r in rows if r.get("processes", 1) == 1}
    except (json.JSONDecodeError, UnicodeDecodeError) as err:
        raise ValueError(f"--compare {rust_json}: not JSON ({err})") from None
    except (KeyError, TypeError, ValueError):
        raise ValueError(
            f"--compare {rust_json}: not the Rust benchmark's JSON (`cargo bench -p vehicle_sim --bench "
            'throughput -- --json PATH`: a "sim" list of num_envs, threads, env_steps_per_s)'
        ) from None


def compare(summary: dict[str, Any], rust: dict[tuple[int, int], float]) -> None:
    """Prints each BatchSim rate as a share of the Rust benchmark's at the same size."""
    shares = []
    for row in summary["sim"]:
        key = (row["num_envs"], row["threads"])
        if key in rust:
            share = row["env_steps_per_s"] / rust[key]
            shares.append({"num_envs": key[0], "threads": key[1], "share_of_rust": round(share, 3)})
            print(f"num_envs {key[0]:>5} threads {key[1]}: {100 * share:5.1f}% of Rust")
    summary["vs_rust"] = shares


def _main(argv: list[str] | None = None) -> int:
    given = sys.argv[1:] if argv is None else argv
    if "--learner" in given:  # one door to the learners' benchmark: its own command line
        from qcsac.bench import learner as learner_bench

        return learner_bench._main([a for a in given if a != "--learner"])
    parser = Parser(prog=PROG, description=__doc__)
    parser.add_argument("--seconds", type=float, default=2.0, help="measuring time per case and round [s]")
    parser.add_argument("--rounds", type=int, default=3, help="rounds over all cases (medians over these)")
    add_threads(
        parser, "simulator", many=True, help="the simulator threads to measure, a list (default: 1 and all cores)"
    )
    parser.add_argument("--simd-ab", action="store_true", help="add the tire model's scalar vs vector A/B")
    parser.add_argument("--json", type=Path, help="write the summary here")
    parser.add_argument("--compare", type=Path, help="JSON of `cargo bench ... -- --json PATH` to compare with")
    parser.add_argument(
        "--learner",
        action="store_true",
        help="the learners' benchmark instead, python -m qcsac.bench.learner, with its options (see its --help)",
    )
    parser.add_argument("--child", nargs=3, metavar=("ENVS", "THREADS", "SECONDS"), help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.seconds <= 0 or args.rounds < 1:
        parser.error("--seconds must be positive, --rounds at least 1")
    if args.child:
        _child(int(args.child[0]), int(args.child[1]), float(args.child[2]))
        return 0
    rust = rust_rates(args.compare) if args.compare else None  # before the minute of measuring
    cores = os.cpu_count() or 1
    threads = args.threads or sorted({1, cores})
    summary = run(args.seconds, threads, args.rounds, args.simd_ab)
    if rust is not None:
        compare(summary, rust)
    if args.json:
        write_json(args.json, summary)
    return 0


def main(argv: list[str] | None = None) -> int:
    """Entry point: measure and print, optionally write JSON; one-line errors (exit 2), Ctrl-C 130."""
    return run_cli(_main, argv, PROG)


if __name__ == "__main__":
    sys.exit(main())
