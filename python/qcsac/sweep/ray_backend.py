"""The Ray backend: each run is :func:`~qcsac.sweep.runner.execute` as a ``ray.remote``
task of one CPU, so a cluster runs as many at once as it has CPUs.

The results are the run folders: a task writes its run into ``ROOT/NAME`` on the node
that runs it, and the driver reads the folders for progress, states and the summary. On
one machine that is simply the local disk; **a multi-node cluster needs ``--root`` on a
filesystem every node and the driver mount at the same path** (NFS, a cloud volume),
and the nodes need qcsac installed with the same code. Relative paths in the settings
(``demos``) resolve in the driver's working directory where a node has it.

Without ``--address`` a local Ray is started with ``--workers`` CPUs (and stopped at the
end); with it, ``ray.init(address=...)`` joins that cluster (``auto``: the one this
machine is part of). A task whose worker dies is retried by Ray (its default
``max_retries``) and resumes from the run's checkpoint. Ctrl-C cancels the tasks: a
running one stops its train child, which writes a checkpoint.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from typing import Any

from qcsac.extras import require
from qcsac.sweep.grid import RunSpec
from qcsac.sweep.progress import REDRAW_S, ProgressView
from qcsac.sweep.runner import RunResult, execute


def run_ray(
    specs: Sequence[RunSpec], workers: int, threads: int, address: str | None, view: ProgressView
) -> tuple[list[RunResult], bool]:
    """Each run's result, in ``specs`` order, and whether the sweep was interrupted."""
    ray: Any = require("ray", "study", "--backend ray")
    started_here = not ray.is_initialized()
    if started_here:
        options = {"address": address} if address else {"num_cpus": workers, "include_dashboard": False}
        ray.init(**options, logging_level="WARNING")
    task = ray.remote(num_cpus=1)(execute)
    try:
        refs = {task.remote(spec, threads, None, os.getcwd()): spec for spec in specs}
        results: dict[str, RunResult] = {}
        pending = list(refs)
        interrupted = False
        try:
            while pending:
                done, pending = ray.wait(pending, num_returns=1, timeout=REDRAW_S)
                for ref in done:
                    results[refs[ref].name] = _result(ray, ref, refs[ref])
                    view.record(results[refs[ref].name])
                view.refresh()
        except KeyboardInterrupt:
            interrupted = True
            for ref in pending:
                ray.cancel(ref)
            for ref in pending:
                spec = refs[ref]
                result = _result(ray, ref, spec)
                if result.began_as is None:  # cancelled: stopped mid-run, or never started
                    result.state = "interrupted" if view.state(spec) == "running" else "pending"
                    result.error = []
                results[spec.name] = result
                view.record(result)
    finally:
        if started_here:
            ray.shutdown()
    return [results[s.name] for s in specs], interrupted


def _result(ray: Any, ref: Any, spec: RunSpec) -> RunResult:
    """The task's result; a task Ray could not run (a lost node, an import error there)
    breaks only that run, with Ray's message."""
    try:
        result: RunResult = ray.get(ref)
    except Exception as err:
        lines = [line for line in str(err).splitlines() if line.strip()] or [type(err).__name__]
        return RunResult(spec.name, None, "broken", error=lines[-8:])
    return result
