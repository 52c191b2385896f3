"""Where a fixed policy's test score stops being bit-identical across CPUs.

Re-scores committed study policies on this machine under torch's kernel choices and
compares them with the committed scores (made on another CPU), bit for bit:

- ``native``: what this CPU picks (ATen's widest SIMD kernels, oneMKL's own dispatch);
- ``aten-default``: ATen's scalar-width kernels (``ATEN_CPU_CAPABILITY=default``);
- ``mkl-compatible``: oneMKL's conditional numerical reproducibility (``MKL_CBWR=COMPATIBLE``);
- ``mkl-avx2``: oneMKL's reproducible AVX2 branch (``MKL_CBWR=AVX2``), which every
  AVX2 CPU can run.

For two variants it reports per episode the first control step whose actions differ, by
how many float32 ulps, and whether the car had passed the last obstacle by then. Each
variant runs in a child process, since both switches are read when torch loads.

``python tools/cross_cpu.py RUN [RUN ...] --out results/cross-cpu-v2/report.json``
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from qcsac.run_folder import score_file_name
from qcsac.scoring import TEST_EPISODES
from qcsac.sim import Outcome

VARIANTS: dict[str, dict[str, str]] = {
    "native": {},
    "aten-default": {"ATEN_CPU_CAPABILITY": "default"},
    "mkl-compatible": {"MKL_CBWR": "COMPATIBLE"},
    "mkl-avx2": {"MKL_CBWR": "AVX2"},
}
VISIBLE = 1e-3
"""An action difference a driver could see: a thousandth of the full range."""
SCORE_FILE = score_file_name(0, TEST_EPISODES)


def play(run: Path, out: Path, episodes: int) -> None:
    """Child: the first episode of each test env, with every step's actions and the car's x, on
    the benchmark version of the committed score it is compared with."""
    import json

    import torch

    from qcsac.policy import load_policy
    from qcsac.scoring import evaluation_batch, test_sim_seed
    from qcsac.sim import FirstEpisodes, recorded_benchmark

    torch.set_num_threads(1)
    policy = load_policy(run)
    benchmark = recorded_benchmark(json.loads((run / SCORE_FILE).read_text()))
    sim, obs = evaluation_batch(episodes, test_sim_seed(0), threads=1, benchmark=benchmark)
    last_obstacle_x = np.array([sim.scene(k)["obstacles"][:, 2].max() for k in range(episodes)])
    played = FirstEpisodes(sim, obs, lambda o, _: policy(o))
    actions, xs = [], []
    for step in played:
        actions.append(np.where(step.running[:, None], step.actions, np.nan))
        xs.append(np.where(step.running, sim.vehicle_state(last_step=True)["x"], np.nan))
    ended, returns = played.outcome, played.returns
    np.savez(
        out,
        outcomes=ended,
        returns=returns,
        actions=np.stack(actions),
        x=np.stack(xs),
        last_obstacle_x=last_obstacle_x,
        capability=torch.backends.cpu.get_cpu_capability(),
    )


def ulps(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance in float32 units in the last place (same-sign values)."""
    ia, ib = a.astype(np.float32).view(np.int32).astype(np.int64), b.astype(np.float32).view(np.int32).astype(np.int64)
    return np.asarray(np.abs(ia - ib))


def divergence(a: dict[str, Any], b: dict[str, Any]) -> dict[str, Any]:
    """Per episode: the first step whose actions differ, its ulps, and where the car was."""
    steps = min(len(a["actions"]), len(b["actions"]))
    differs = ~np.all((a["actions"][:steps] == b["actions"][:steps]) | np.isnan(a["actions"][:steps]), axis=2)
    episodes: list[dict[str, Any]] = []
    gap = np.nan_to_num(np.abs(a["actions"][:steps] - b["actions"][:steps]).max(axis=2), nan=0.0)
    for k in np.flatnonzero(differs.any(axis=0)):
        t = int(np.argmax(differs[:, k]))
        seen = int(np.argmax(gap[:, k] > VISIBLE)) if (gap[:, k] > VISIBLE).any() else None
        episodes.append(
            {
                "episode": int(k),
                "first_step": t,
                "ulps": int(ulps(a["actions"][t, k], b["actions"][t, k]).max()),
                "past_last_obstacle": bool(a["x"][t, k] > a["last_obstacle_x"][k]),
                "first_visible_step": seen,
                "visible_past_last_obstacle": None if seen is None else bool(a["x"][seen, k] > a["last_obstacle_x"][k]),
                "same_outcome": bool(a["outcomes"][k] == b["outcomes"][k]),
                "same_return": bool(a["returns"][k] == b["returns"][k]),
            }
        )
    return {
        "episodes_with_different_actions": len(episodes),
        "first_difference_past_last_obstacle": sum(e["past_last_obstacle"] for e in episodes),
        "max_ulps_at_first_difference": max((e["ulps"] for e in episodes), default=0),
        "episodes_with_visible_differences": sum(e["first_visible_step"] is not None for e in episodes),
        "visible_first_past_last_obstacle": sum(bool(e["visible_past_last_obstacle"]) for e in episodes),
        "different_returns": int((a["returns"] != b["returns"]).sum()),
        "different_outcomes": int((a["outcomes"] != b["outcomes"]).sum()),
        "episodes": episodes,
    }


def trained_on(run: Path) -> list[str]:
    """The CPUs of the run's start and resumes (score files do not record theirs)."""
    config = json.loads((run / "config.json").read_text())
    parts = [config.get("hardware")] + [r.get("hardware") for r in config.get("resumes", [])]
    return [p["cpu"] for p in parts if p]


def committed(run: Path) -> dict[str, Any]:
    score: dict[str, Any] = json.loads((run / SCORE_FILE).read_text())
    return score


def against_committed(played: dict[str, Any], score: dict[str, Any]) -> dict[str, Any]:
    from qcsac.sim import OUTCOME_LABELS

    labels = [OUTCOME_LABELS[int(o)] for o in played["outcomes"]]
    rounded = np.round(played["returns"], 4)  # the score file keeps four decimals
    theirs = np.array(score["episode_returns"])
    differ = np.flatnonzero(rounded != theirs)
    outcome = np.array(labels)
    return {
        "different_outcomes": int((outcome != np.array(score["episode_outcomes"])).sum()),
        "different_returns": len(differ),
        "different_returns_in_successes": int(
            sum(score["episode_outcomes"][k] == Outcome.SUCCESS.label for k in differ)
        ),
    }


def main() -> int:
    parser = argparse.ArgumentParser(prog="tools/cross_cpu.py", description=__doc__.split("\n\n")[0])
    parser.add_argument("runs", nargs="*", type=Path, help="committed run folders with a score on the test set")
    parser.add_argument("--episodes", type=int, default=TEST_EPISODES)
    parser.add_argument("--out", type=Path, required=True, help="the report (JSON)")
    parser.add_argument("--child", nargs=2, metavar=("RUN", "NPZ"), help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        play(Path(args.child[0]), Path(args.child[1]), args.episodes)
        return 0
    from qcsac.learn.hardware import capability

    report: dict[str, Any] = {"cpu": capability(), "variants": VARIANTS, "runs": {}}
    with tempfile.TemporaryDirectory() as tmp:
        for run in args.runs:
            played: dict[str, dict[str, Any]] = {}
            for name, env in VARIANTS.items():
                npz = Path(tmp) / f"{run.name}-{name}.npz"
                child_env = os.environ | env | {"OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
                child = ["--child", str(run), str(npz), "--episodes", str(args.episodes), "--out", "-"]
                cmd = [sys.executable, __file__, *child]
                subprocess.run(cmd, env=child_env, check=True)
                with np.load(npz) as data:
                    played[name] = {k: data[k] for k in data.files}
            score = committed(run)
            report["runs"][run.name] = {
                "trained_on": trained_on(run),
                "capability": {n: str(p["capability"]) for n, p in played.items()},
                "against_committed": {n: against_committed(p, score) for n, p in played.items()},
                "native_vs": {n: divergence(played["native"], p) for n, p in played.items() if n != "native"},
            }
            print(json.dumps({run.name: report["runs"][run.name]["against_committed"]}), flush=True)
    args.out.write_text(json.dumps(report, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
