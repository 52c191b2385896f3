"""The sweep's ``--json`` summary: each run as its folder and result describe it, and totals."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from qcsac import run_folder
from qcsac.sweep import rundir
from qcsac.sweep.grid import RunSpec
from qcsac.sweep.runner import RunResult

STATES = ("finished", "broken", "interrupted", "pending")


def run_entry(spec: RunSpec, result: RunResult) -> dict[str, Any]:
    """name, dir, args, began_as, state, exit_code, wall_s, episodes, target_episodes,
    env_steps, held_out (last periodic evaluation or None), log, and error for a broken run."""
    progress = run_folder.MetricsFollower(spec.out).read()
    return {
        "name": spec.name,
        "dir": str(spec.out),
        "args": spec.args,
        "began_as": result.began_as,
        "state": result.state,
        "exit_code": result.exit_code,
        "wall_s": round(result.wall_s, 3),
        "episodes": progress.episodes,
        "target_episodes": spec.target_episodes,
        "env_steps": progress.env_steps,
        "held_out": rundir.held_out(spec.out),
        "log": str(spec.out / run_folder.LOG),
        "error": result.error,
    }


def summary(
    specs: Sequence[RunSpec], results: Sequence[RunResult], backend: str, root: Path, wall_s: float
) -> dict[str, Any]:
    """The whole sweep; ``totals`` counts runs by state, ``skipped`` those found finished."""
    runs = [run_entry(spec, result) for spec, result in zip(specs, results)]
    totals: dict[str, Any] = {"runs": len(runs), **{s: sum(r["state"] == s for r in runs) for s in STATES}}
    totals["skipped"] = sum(r["began_as"] == "finished" for r in runs)
    totals["episodes"] = sum(r["episodes"] for r in runs)
    totals["wall_s"] = round(wall_s, 3)
    return {"backend": backend, "root": str(root), "runs": runs, "totals": totals}
