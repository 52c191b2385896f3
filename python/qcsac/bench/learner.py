"""Gradient updates per second of the learners, against Stable-Baselines3's SAC, per precision.

Equal work on both sides: SAC, 2 × width MLPs for actor and each critic, batch 256,
one critic, actor, temperature and target step per update, on the same device and
thread count. QC-SAC's full update (256 RL + 256 demonstration rows, QNfD's 512-row
critic batch, QCO's extra target pass) is reported beside it, in each ``--precision``.

Two more figures, because the machine may be shared: the precision A/B of QC-SAC's update
measured in interleaved rounds (fp32, bf16, fp32, bf16, …) on a fixed thread count, as the
median and range of the per-round ratio; and the machine-level figure, QC-SAC env-steps/s
of whole training runs (simulator, replay sampling and update) summed over a 2-run sweep
(two processes at one torch thread each, as ``qcsac.sweep`` runs them), against one run
at torch's default threads. Stacked seeds (several seeds' networks in one batched pass)
are not implemented, so that axis is reported as such.

The update paths (``--update-paths``, docs/learners.md, Update path): per width, QC-SAC's
eager, fused and compiled steps and a 512×256×256 fp32 matmul, measured in interleaved rounds
(eager, fused, compiled, matmul, eager, …) at one torch thread, quiet and with a busy loop on another core;
each round's updates/s both by the wall clock and by this process's CPU time (which a
shared machine's other jobs do not inflate), and the fraction of the matmul's rate that
the update reaches: FLOPs per update (torch's profiler, counted on the eager step, so that
work the fused step leaves out counts for it) × updates/s ÷ the matmul's FLOP/s, medians
of the per-round figures. The machine's load average is recorded with them.

``python -m qcsac.bench.learner [--seconds S] [--precision fp32 bf16] [--json PATH]``;
``python -m qcsac.bench.learner --update-paths [--rounds N] [--json PATH]`` for the paths alone.
"""

from __future__ import annotations

import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch

from qcsac._cli import Parser
from qcsac._cli import run as run_cli
from qcsac._io import write_json
from qcsac.learn import fused
from qcsac.learn.hardware import MATMUL, cpu_model
from qcsac.learn.learner import Learner
from qcsac.learn.settings import PRECISIONS, UPDATE_PATHS, TrainSettings
from qcsac.learn.transitions import Batch
from qcsac.sim import ACTION_SIZE, OBSERVATION_SIZE

PROG = "python -m qcsac.bench.learner"
OBS, ACT = OBSERVATION_SIZE, ACTION_SIZE
WIDTHS = (64, 128, 256)
STACKED_SEEDS = "not implemented: each seed is its own process (qcsac.sweep); no stacked-network learner exists"


def _random_batch(n: int, g: torch.Generator) -> Batch:
    return Batch(
        torch.rand(n, OBS, generator=g) * 20,
        torch.rand(n, ACT, generator=g) * 2 - 1,
        torch.randn(n, generator=g),
        torch.rand(n, OBS, generator=g) * 20,
        (torch.rand(n, generator=g) < 0.01).float(),
    )


class _UpdateRate:
    """Updates/s of one :class:`Learner` on fixed random batches, measurable repeatedly."""

    def __init__(
        self, method: str, width: int, batch: int, device: str, precision: str, update_path: str = "eager"
    ) -> None:
        settings = TrainSettings(
            method=method,
            hidden=width,
            batch_size=batch,
            learning_starts=batch,
            device=device,
            precision=precision,
            update_path=update_path,
        )
        self.learner = Learner(settings, OBS, ACT)
        if update_path == "compiled":  # at once: the benchmark times the compiled step
            self.learner.phases = fused.Phases(compile_after=0)
        g = torch.Generator().manual_seed(0)
        self.rl = Batch(*(t.to(device) for t in _random_batch(batch, g).fields()))
        self.demo = Batch(*(t.to(device) for t in _random_batch(batch, g).fields()))
        self.device = device
        for _ in range(5):
            self.learner.update(self.rl, self.demo)

    def measure(self, seconds: float) -> float:
        count, start = 0, time.perf_counter()
        while time.perf_counter() - start < seconds or count < 10:
            self.learner.update(self.rl, self.demo)
            count += 1
        if self.device == "cuda":
            torch.cuda.synchronize()
        return count / (time.perf_counter() - start)

    def measure_both(self, seconds: float) -> tuple[float, float]:
        """Updates/s by the wall clock and by this process's CPU time (CPU only)."""
        count, start, cpu = 0, time.perf_counter(), time.process_time()
        while time.perf_counter() - start < seconds or count < 5:
            self.learner.update(self.rl, self.demo)
            count += 1
        return count / (time.perf_counter() - start), count / (time.process_time() - cpu)

    def flops(self, updates: int = 5) -> float:
        """FLOPs of one update, as torch's profiler counts them (its matmuls)."""
        from torch.profiler import ProfilerActivity, profile

        with profile(activities=[ProfilerActivity.CPU], with_flops=True) as prof:
            for _ in range(updates):
                self.learner.update(self.rl, self.demo)
        return float(sum(e.flops for e in prof.key_averages())) / updates


def _matmul_rates(seconds: float) -> tuple[float, float]:
    """GFLOP/s of the 512×256×256 fp32 product, by the wall clock and by CPU time."""
    m, k, n = MATMUL
    gen = torch.Generator().manual_seed(0)
    a, b = torch.randn(m, k, generator=gen), torch.randn(k, n, generator=gen)
    torch.mm(a, b)
    count, start, cpu = 0, time.perf_counter(), time.process_time()
    while time.perf_counter() - start < seconds or count < 20:
        torch.mm(a, b)
        count += 1
    flop = 2 * m * k * n * count / 1e9
    return flop / (time.perf_counter() - start), flop / (time.process_time() - cpu)


_BUSY_LOOP = "import torch\ntorch.set_num_threads(1)\na = torch.randn(512, 256)\nwhile True:\n    a @ a.T"


def _median_range(values: list[float], digits: int) -> dict[str, Any]:
    return {
        "median": round(statistics.median(values), digits),
        "range": [round(min(values), digits), round(max(values), digits)],
    }


def update_paths(
    widths: tuple[int, ...] = WIDTHS, seconds: float = 1.0, rounds: int = 7, busy: bool = False, method: str = "qcsac"
) -> list[dict[str, Any]]:
    """Each path's updates/s and fraction of the matmul rate per width, interleaved rounds at
    one torch thread (``busy``: with a one-thread matmul loop running in another process)."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    loop = subprocess.Popen([sys.executable, "-c", _BUSY_LOOP]) if busy else None
    try:
        rows = []
        for width in widths:
            rates = {p: _UpdateRate(method, width, 256, "cpu", "fp32", p) for p in UPDATE_PATHS}
            compile_s = rates["compiled"].learner.phases.compile_s
            gflop = rates["eager"].flops() / 1e9
            load = os.getloadavg()[0]
            per_round: dict[str, list[float]] = {}
            for _ in range(rounds):
                for path, rate in rates.items():
                    wall, cpu = rate.measure_both(seconds)
                    per_round.setdefault(f"{path}_wall", []).append(wall)
                    per_round.setdefault(f"{path}_cpu", []).append(cpu)
                wall, cpu = _matmul_rates(seconds / 2)
                per_round.setdefault("matmul_wall", []).append(wall)
                per_round.setdefault("matmul_cpu", []).append(cpu)
            row: dict[str, Any] = {
                "method": method,
                "width": width,
                "batch": 256,
                "threads": 1,
                "other_core": "busy loop" if busy else "as found",
                "rounds": rounds,
                "gflop_per_update": round(gflop, 4),
                "compile_s": None if compile_s is None else round(compile_s, 1),
                "compile_cache_hits": rates["compiled"].learner.phases.cache_hits,
                "load_average_1min": {"before": round(load, 2), "after": round(os.getloadavg()[0], 2)},
            }
            for clock in ("wall", "cpu"):
                matmul = per_round[f"matmul_{clock}"]
                row[f"matmul_gflops_{clock}"] = _median_range(matmul, 1)
                for path in UPDATE_PATHS:
                    ups = per_round[f"{path}_{clock}"]
                    row[f"{path}_updates_per_s_{clock}"] = _median_range(ups, 1)
                    row[f"{path}_matmul_fraction_{clock}"] = _median_range(
                        [gflop * u / g for u, g in zip(ups, matmul)], 3
                    )
                    if path != "eager":
                        ratios = [a / b for a, b in zip(ups, per_round[f"eager_{clock}"])]
                        row[f"{path}_vs_eager_{clock}"] = _median_range(ratios, 2)
            rows.append(row)
            print(json.dumps(row), flush=True)
        return rows
    finally:
        torch.set_num_threads(threads)
        if loop is not None:
            loop.kill()
            loop.wait()


def _runnable_others() -> int | None:
    """Tasks runnable right now besides this one (``/proc/loadavg``'s fourth field; None off Linux):
    unlike the load average, it does not remember the job that stopped a minute ago."""
    try:
        running = Path("/proc/loadavg").read_text().split()[3].split("/")[0]
    except (OSError, IndexError):
        return None
    return max(int(running) - 1, 0)


def update_paths_summary(seconds: float, rounds: int) -> dict[str, Any]:
    """The update-path benchmark as written to ``results/bench/``: as found, then with a busy loop."""
    load, cpus, others = os.getloadavg()[0], os.cpu_count(), _runnable_others()
    busy = others > 0 if others is not None else cpus is not None and load > 0.5 * cpus
    seen = "" if others is None else f"{others} other tasks runnable at the start; "
    conditions = f"{seen}1-minute load average {load:.1f} on {cpus} CPUs (it lags by a minute)" + (
        ": other jobs share the cores, so the wall-clock rates are depressed and noisy; "
        "the CPU-time rates and the per-round ratios are the comparable figures"
        if busy
        else ": quiet"
    )
    return {
        "cpu": cpu_model(),
        "cpus": cpus,
        "conditions": conditions,
        "matmul": list(MATMUL),
        "as_found": update_paths(seconds=seconds, rounds=rounds),
        "busy_loop_on_another_core": update_paths(seconds=seconds, rounds=rounds, busy=True),
    }


def ours(method: str, width: int, batch: int, seconds: float, device: str, precision: str = "fp32") -> float:
    """Updates/s of :class:`Learner` on fixed random batches."""
    return _UpdateRate(method, width, batch, device, precision).measure(seconds)


def precision_ab(width: int, seconds: float, device: str, rounds: int, precisions: list[str]) -> dict[str, Any]:
    """QC-SAC updates/s per precision, measured in interleaved rounds; each precision's ratio
    to the first one is taken per round (so a load change between rounds cancels)."""
    rates = {p: _UpdateRate("qcsac", width, 256, device, p) for p in precisions}
    per_round: dict[str, list[float]] = {p: [] for p in precisions}
    for _ in range(rounds):
        for p in precisions:
            per_round[p].append(rates[p].measure(seconds))
    base = precisions[0]
    row: dict[str, Any] = {"device": device, "width": width, "batch": 256, "threads": torch.get_num_threads()}
    row["rounds"] = rounds
    for p in precisions:
        row[f"{p}_updates_per_s_median"] = round(statistics.median(per_round[p]), 1)
        row[f"{p}_updates_per_s_range"] = [round(min(per_round[p]), 1), round(max(per_round[p]), 1)]
        if p != base:
            ratios = [a / b for a, b in zip(per_round[p], per_round[base])]
            row[f"{p}_vs_{base}_median"] = round(statistics.median(ratios), 2)
            row[f"{p}_vs_{base}_range"] = [round(min(ratios), 2), round(max(ratios), 2)]
    return row


def training_rate(precision: str, seconds: float, warmup_steps: int = 300) -> float:
    """Env-steps/s of a QC-SAC training run (default settings, one env) after its first
    ``warmup_steps`` steps (updates start at 256), over ``seconds``; its folder is temporary."""
    from qcsac.learn.trainer import Trainer

    settings = TrainSettings(
        method="qcsac", precision=precision, episodes=10**9, eval_every=0, checkpoint_every=0, status_every=0
    )
    with tempfile.TemporaryDirectory() as out:
        trainer = Trainer(settings, Path(out))
        start = time.perf_counter()
        while trainer.env_steps < warmup_steps:
            trainer._iteration(start)
        steps, start = trainer.env_steps, time.perf_counter()
        while time.perf_counter() - start < seconds:
            trainer._iteration(start)
        rate = (trainer.env_steps - steps) / (time.perf_counter() - start)
        trainer.log.close()
    return rate


def _training_processes(count: int, threads: int | None, precision: str, seconds: float) -> list[float]:
    """``count`` concurrent training processes (torch threads: ``threads``, None: torch's default)."""
    env = dict(os.environ)
    if threads is not None:
        env.update(OMP_NUM_THREADS=str(threads), MKL_NUM_THREADS=str(threads))
    code = f"from qcsac.bench.learner import training_rate; print(training_rate({precision!r}, {seconds!r}))"
    procs = [
        subprocess.Popen([sys.executable, "-c", code], env=env, stdout=subprocess.PIPE, text=True) for _ in range(count)
    ]
    rates = []
    for proc in procs:
        out, _ = proc.communicate()
        if proc.returncode != 0:
            raise RuntimeError(f"a benchmark training process failed (exit code {proc.returncode})")
        rates.append(float(out.strip().splitlines()[-1]))
    return rates


def machine(seconds: float, precisions: list[str]) -> dict[str, Any]:
    """QC-SAC env-steps/s summed over a 2-run sweep (one torch thread each) per precision,
    and of one fp32 run at torch's default threads, measured one after the other."""
    single = _training_processes(1, None, "fp32", seconds)[0]
    out: dict[str, Any] = {
        "cpus": os.cpu_count(),
        "seconds": seconds,
        "one_run_fp32_default_threads_env_steps_per_s": round(single, 1),
    }
    for p in precisions:
        rates = _training_processes(2, 1, p, seconds)
        out[f"sweep_2_runs_{p}_env_steps_per_s"] = [round(r, 1) for r in rates]
        out[f"sweep_2_runs_{p}_summed"] = round(sum(rates), 1)
        out[f"sweep_2_runs_{p}_vs_one_run"] = round(sum(rates) / single, 2)
    return out


def stable_baselines3(width: int, batch: int, seconds: float, device: str) -> float | None:
    """Updates/s of SB3's ``SAC.train`` on a filled replay buffer (None without SB3)."""
    try:
        import gymnasium as gym
        from stable_baselines3 import SAC
        from stable_baselines3.common.logger import configure
    except ImportError:
        return None

    class _Box(gym.Env[np.ndarray, np.ndarray]):
        observation_space = gym.spaces.Box(0.0, 100.0, (OBS,), np.float32)
        action_space = gym.spaces.Box(-1.0, 1.0, (ACT,), np.float32)

    model = SAC(
        "MlpPolicy", _Box(), batch_size=batch, policy_kwargs={"net_arch": [width, width]}, device=device, seed=0
    )
    model.set_logger(configure(folder=None, format_strings=[]))
    rng = np.random.default_rng(0)
    assert model.replay_buffer is not None
    for _ in range(2 * batch):
        model.replay_buffer.add(
            rng.uniform(0, 20, (1, OBS)).astype(np.float32),
            rng.uniform(0, 20, (1, OBS)).astype(np.float32),
            rng.uniform(-1, 1, (1, ACT)).astype(np.float32),
            rng.normal(size=1).astype(np.float32),
            np.zeros(1),
            [{}],
        )
    model.train(gradient_steps=5, batch_size=batch)
    count, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds or count < 10:
        model.train(gradient_steps=10, batch_size=batch)
        count += 10
    return count / (time.perf_counter() - start)


def run(
    seconds: float = 2.0,
    precisions: list[str] | None = None,
    rounds: int = 5,
    precision_ab_threads: int = 1,
    machine_seconds: float = 20.0,
) -> dict[str, Any]:
    """The learner benchmark: per device, width, precision and method, SB3 at equal sizes
    (fp32); the interleaved precision A/B on ``precision_ab_threads`` threads; the machine figure
    (``machine_seconds`` 0: left out)."""
    precisions = list(precisions or PRECISIONS)
    load_before = os.getloadavg()[0]
    devices = ["cpu"] + (["cuda"] if torch.cuda.is_available() else [])
    rows = []
    for device in devices:
        for width in WIDTHS:
            sb3 = stable_baselines3(width, 256, seconds, device)
            for precision in precisions:
                sac = ours("sac", width, 256, seconds, device, precision)
                qcsac = ours("qcsac", width, 256, seconds, device, precision)
                rows.append(
                    {
                        "device": device,
                        "width": width,
                        "batch": 256,
                        "precision": precision,
                        "threads": torch.get_num_threads(),
                        "sac_updates_per_s": round(sac, 1),
                        "qcsac_updates_per_s": round(qcsac, 1),
                        "sb3_sac_updates_per_s": None if sb3 is None else round(sb3, 1),
                        "sac_speedup_vs_sb3": None if sb3 is None else round(sac / sb3, 2),
                    }
                )
    threads = torch.get_num_threads()
    torch.set_num_threads(precision_ab_threads)
    try:
        ab = [precision_ab(w, seconds, d, rounds, precisions) for d in devices for w in WIDTHS]
    finally:
        torch.set_num_threads(threads)
    summary: dict[str, Any] = {"learner": rows, "precision_ab": ab, "stacked_seeds": STACKED_SEEDS}
    if machine_seconds > 0:
        summary["machine"] = machine(machine_seconds, precisions)
    # A shared machine's other load: above ~0 the absolute rates are not this code's alone.
    summary["load_average_1min"] = {"before": round(load_before, 2), "after": round(os.getloadavg()[0], 2)}
    return summary


def _main(argv: list[str] | None = None) -> int:
    parser = Parser(prog=PROG, description=__doc__)
    parser.add_argument("--seconds", type=float, default=2.0, help="measuring time per case [s] (default: 2)")
    parser.add_argument("--precision", nargs="+", choices=PRECISIONS, help="precisions (default: all)")
    parser.add_argument("--rounds", type=int, default=5, help="interleaved rounds of the precision A/B (default: 5)")
    parser.add_argument(
        "--precision-ab-threads", type=int, default=1, help="torch threads of the precision A/B (default: 1)"
    )
    parser.add_argument(
        "--machine-seconds", type=float, default=20.0, help="measuring time of each training run [s] (0: skip)"
    )
    parser.add_argument(
        "--stacked-seeds", action="store_true", help="the stacked-seeds axis (not implemented; reported as such)"
    )
    parser.add_argument(
        "--update-paths",
        action="store_true",
        help="only the update paths' benchmark (eager, fused, compiled; per width)",
    )
    parser.add_argument("--json", type=Path, help="write the summary here")
    args = parser.parse_args(argv)
    if args.stacked_seeds:
        parser.error(f"--stacked-seeds: {STACKED_SEEDS}")
    if args.seconds <= 0 or args.rounds < 1 or args.precision_ab_threads < 1 or args.machine_seconds < 0:
        parser.error(
            "--seconds must be positive, --rounds and --precision-ab-threads at least 1, --machine-seconds at least 0"
        )
    if args.update_paths:
        paths = update_paths_summary(args.seconds / 2, args.rounds)
        if args.json:
            write_json(args.json, paths)
        return 0
    summary = run(args.seconds, args.precision, args.rounds, args.precision_ab_threads, args.machine_seconds)
    for key in ("learner", "precision_ab"):
        for row in summary[key]:
            print(json.dumps(row))
    if "machine" in summary:
        print(json.dumps(summary["machine"]))
    if args.json:
        write_json(args.json, summary)
    return 0


def main(argv: list[str] | None = None) -> int:
    """Entry point: measure, print each row, optionally write JSON; one-line errors (exit 2), Ctrl-C 130."""
    return run_cli(_main, argv, PROG)


if __name__ == "__main__":
    sys.exit(main())
