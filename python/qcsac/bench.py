"""Throughput from Python: one gymnasium env, and ``BatchSim`` at 1, 64, 256, 1,024 envs.

``python -m qcsac.bench [--seconds S] [--json PATH] [--compare RUST_JSON]`` measures
env-steps per second under uniformly random actions (so episodes end and autoreset as
in exploration), the same workload as ``cargo bench -p vehicle_sim --bench
throughput``. With ``--compare`` it prints each BatchSim rate as a share of the Rust
one at the same envs and threads: the cost of the Python boundary. Targets: the
single env at least 20,000 steps/s, BatchSim(256) at least 80% of Rust.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from qcsac import ENV_ID
from qcsac.sim import ACTION_SIZE, BatchSim

BATCH_SIZES = (1, 64, 256, 1024)
_ACTION_SETS = 64


def _random_actions(shape: tuple[int, ...], seed: int = 1) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return rng.uniform(-1.0, 1.0, size=(_ACTION_SETS, *shape)).astype(np.float32)


def batch_rate(num_envs: int, threads: int, seconds: float) -> float:
    """Env-steps per second of ``BatchSim(num_envs, threads=threads)``."""
    sim = BatchSim(num_envs, seed=0, threads=threads)
    actions = _random_actions((num_envs, ACTION_SIZE))
    for a in actions[:4]:
        sim.step(a)
    steps = 0
    start = time.perf_counter()
    while time.perf_counter() - start < seconds or steps < 8:
        sim.step(actions[steps % _ACTION_SETS])
        steps += 1
    return steps * num_envs / (time.perf_counter() - start)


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


def run(seconds: float, thread_counts: list[int]) -> dict[str, Any]:
    """All measurements, as the JSON summary (SPEC §9)."""
    rows = []
    print(f"{'num_envs':>9} {'threads':>8} {'env_steps_per_s':>16}")
    for num_envs in BATCH_SIZES:
        for threads in thread_counts:
            rate = batch_rate(num_envs, threads, seconds)
            print(f"{num_envs:>9} {threads:>8} {rate:>16.0f}")
            rows.append({"num_envs": num_envs, "threads": threads, "env_steps_per_s": round(rate, 1)})
    single = gym_rate(seconds)
    print(f"gymnasium env ({ENV_ID}): {single:.0f} steps/s")
    return {
        "sim": rows,
        "gym_env": {"id": ENV_ID, "env_steps_per_s": round(single, 1)},
        "machine": {
            "cpus": os.cpu_count(),
            "python": platform.python_version(),
            "platform": platform.platform(),
        },
        "seconds_per_case": seconds,
    }


def compare(summary: dict[str, Any], rust_json: Path) -> None:
    """Prints each BatchSim rate as a share of the Rust benchmark's at the same size."""
    rust = {(r["num_envs"], r["threads"]): r["env_steps_per_s"] for r in json.loads(rust_json.read_text())["sim"]}
    shares = []
    for row in summary["sim"]:
        key = (row["num_envs"], row["threads"])
        if key in rust:
            share = row["env_steps_per_s"] / rust[key]
            shares.append({"num_envs": key[0], "threads": key[1], "share_of_rust": round(share, 3)})
            print(f"num_envs {key[0]:>5} threads {key[1]}: {100 * share:5.1f}% of Rust")
    summary["vs_rust"] = shares


def main(argv: list[str] | None = None) -> None:
    """Command line: measure and print, optionally write JSON."""
    parser = argparse.ArgumentParser(prog="python -m qcsac.bench", description=__doc__)
    parser.add_argument("--seconds", type=float, default=2.0, help="measuring time per case [s]")
    parser.add_argument("--threads", type=int, nargs="+", help="thread counts (default: 1 and all cores)")
    parser.add_argument("--json", type=Path, help="write the summary here")
    parser.add_argument("--compare", type=Path, help="JSON of `cargo bench ... -- --json PATH` to compare with")
    parser.add_argument(
        "--learner", action="store_true", help="gradient updates/s of the learners (and SB3's SAC) instead"
    )
    args = parser.parse_args(argv)
    if args.learner:
        from qcsac.learn import bench as learner_bench

        summary = learner_bench.run(args.seconds)
        for row in summary["learner"]:
            print(json.dumps(row))
        if args.json:
            args.json.parent.mkdir(parents=True, exist_ok=True)
            args.json.write_text(json.dumps(summary, indent=2) + "\n")
        return
    cores = os.cpu_count() or 1
    threads = args.threads or sorted({1, cores})
    summary = run(args.seconds, threads)
    if args.compare:
        compare(summary, args.compare)
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(summary, indent=2) + "\n")


if __name__ == "__main__":
    main()
