"""The run function both backends call: one training run as a ``python -m qcsac.train`` child.

:func:`execute` reads the run folder to decide how to start (skip a finished run, resume
an unfinished one, start a new one), runs train with ``--threads`` torch threads (and
``OMP_NUM_THREADS`` and ``MKL_NUM_THREADS`` set to it) and its output appended to the folder's
``train.log``, and returns a :class:`RunResult`. The child has its own session, so a
Ctrl-C at the terminal reaches only the sweep, which stops each child once with SIGTERM:
train then writes a checkpoint and exits, and the next sweep resumes it. A second
signal would make train stop without one.
"""

from __future__ import annotations

import os
import shlex
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Literal

from qcsac import run_folder
from qcsac.sweep import rundir
from qcsac.sweep.grid import RunSpec

State = Literal["finished", "broken", "interrupted", "pending"]
POLL_S = 0.25
STOP_GRACE_S = 300.0
"""How long a stopped child may take to write its checkpoint before it is killed."""


@dataclass
class RunResult:
    """How one run of a sweep ended."""

    name: str
    began_as: rundir.Begin | None
    """The folder's state when the run was taken up (None: never taken up)."""
    state: State
    """``finished``; ``broken`` (train exited non-zero); ``interrupted`` (stopped by the
    sweep, checkpoint written); ``pending`` (never started)."""
    exit_code: int | None = None
    wall_s: float = 0.0
    """Wall time of this attempt (0 for a run skipped as finished)."""
    error: list[str] = field(default_factory=list)
    """For a broken run: the last lines of its log."""


def command(spec: RunSpec, began_as: rundir.Begin, threads: int = 1) -> list[str]:
    """The train command line that starts or resumes ``spec`` from a folder in state ``began_as``,
    on ``threads`` torch threads (train's default, 1, goes unsaid)."""
    where = ["--resume", str(spec.out)] if began_as == "unfinished" else ["--out", str(spec.out), "--force"]
    # --force only replaces the files of a run that never reached a checkpoint (nothing to resume).
    return [
        sys.executable,
        "-m",
        "qcsac.train",
        *spec.train_flags(),
        *([] if threads == 1 else ["--threads", str(threads)]),
        *where,
        "--json",
        str(spec.out / run_folder.SUMMARY),
    ]


def execute(
    spec: RunSpec, threads: int = 1, stop: Callable[[], bool] | None = None, cwd: str | None = None
) -> RunResult:
    """Runs ``spec`` to its target and says how it ended. ``stop``: polled while the child
    runs; once true the child is stopped (a checkpoint is written). ``cwd``: the child's
    working directory when it exists here (relative paths in the settings resolve in it)."""
    began_as = rundir.begin_state(spec.out, spec.target_episodes)
    if began_as == "finished":
        return RunResult(spec.name, began_as, "finished")
    if began_as == "stranded":
        done = run_folder.read_summary(spec.out) or {}
        return RunResult(
            spec.name,
            began_as,
            "broken",
            error=[
                f"{spec.out} holds a trained run ({done.get('episodes', 'an unknown number of')} episodes) without "
                f"its checkpoint, so it cannot be extended to {spec.target_episodes}; it is left as it is "
                "(move it away to train that run again)"
            ],
        )
    if stop is not None and stop():
        return RunResult(spec.name, None, "pending")
    spec.out.mkdir(parents=True, exist_ok=True)
    argv = command(spec, began_as, threads)
    env = {**os.environ, "OMP_NUM_THREADS": str(threads), "MKL_NUM_THREADS": str(threads)}
    start = time.perf_counter()
    with (spec.out / run_folder.LOG).open("a") as log:
        log.write(f"# qcsac.sweep {time.strftime('%Y-%m-%dT%H:%M:%S')} {began_as} run: {shlex.join(argv)}\n")
        log.flush()
        child = subprocess.Popen(
            argv,
            stdin=subprocess.DEVNULL,
            stdout=log,
            stderr=subprocess.STDOUT,
            env=env,
            cwd=cwd if cwd is not None and os.path.isdir(cwd) else None,
            start_new_session=True,
        )
        stopped = False
        try:
            while (code := _wait(child, POLL_S)) is None:
                if not stopped and stop is not None and stop():
                    child.send_signal(signal.SIGTERM)
                    stopped = True
        except BaseException:  # the sweep itself is going (Ctrl-C, a cancelled Ray task)
            _stop(child, signalled=stopped)
            raise
    wall = time.perf_counter() - start
    if code == 0 and rundir.begin_state(spec.out, spec.target_episodes) == "finished":
        return RunResult(spec.name, began_as, "finished", code, wall)
    if stopped:
        return RunResult(spec.name, began_as, "interrupted", code, wall)
    return RunResult(spec.name, began_as, "broken", code, wall, rundir.log_tail(spec.out))


def _wait(child: subprocess.Popen[bytes], timeout: float) -> int | None:
    try:
        return child.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        return None


def _stop(child: subprocess.Popen[bytes], signalled: bool) -> None:
    if not signalled and child.poll() is None:
        child.send_signal(signal.SIGTERM)
    if _wait(child, STOP_GRACE_S) is None:
        child.kill()
        child.wait()
