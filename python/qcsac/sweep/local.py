"""The local backend: at most ``workers`` runs at once on this machine, each a train child.

A thread per slot waits on its child (:func:`~qcsac.sweep.runner.execute`); the main
thread draws the progress. Ctrl-C (or SIGTERM to the sweep) stops the running children
once each — they write checkpoints — and leaves the queued runs pending.
"""

from __future__ import annotations

import threading
from collections.abc import Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ThreadPoolExecutor, wait

from qcsac.sweep.grid import RunSpec
from qcsac.sweep.progress import REDRAW_S, ProgressView
from qcsac.sweep.runner import RunResult, execute


def run_local(specs: Sequence[RunSpec], workers: int, threads: int, view: ProgressView) -> tuple[list[RunResult], bool]:
    """Each run's result, in ``specs`` order, and whether the sweep was interrupted."""
    stop = threading.Event()
    results: dict[str, RunResult] = {}
    interrupted = False
    with ThreadPoolExecutor(max_workers=workers, thread_name_prefix="qcsac-sweep") as pool:
        futures: dict[Future[RunResult], RunSpec] = {
            pool.submit(execute, spec, threads, stop.is_set): spec for spec in specs
        }
        pending = set(futures)
        try:
            while pending:
                done, pending = wait(pending, timeout=REDRAW_S, return_when=FIRST_COMPLETED)
                for future in done:
                    results[futures[future].name] = _result(future, futures[future])
                    view.record(results[futures[future].name])
                view.refresh()
        except KeyboardInterrupt:
            interrupted = True
            stop.set()
            for future in pending:
                future.cancel()
            wait(pending)
            for future in pending:
                spec = futures[future]
                results[spec.name] = (
                    RunResult(spec.name, None, "pending") if future.cancelled() else _result(future, spec)
                )
                view.record(results[spec.name])
    return [results[s.name] for s in specs], interrupted


def _result(future: Future[RunResult], spec: RunSpec) -> RunResult:
    """The run's result; an error of the sweep's own (a folder it cannot write) breaks only that run."""
    try:
        return future.result()
    except Exception as err:
        return RunResult(spec.name, None, "broken", error=[f"{type(err).__name__}: {err}"])
