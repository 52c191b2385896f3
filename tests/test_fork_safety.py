"""A forked child (multiprocessing 'fork') uses a BatchSim whose rayon pool was started in
the parent: it must work (the binding rebuilds the pool) and never hang. Each child runs
under a timeout, so a deadlock fails the test instead of stalling the suite."""

from __future__ import annotations

import multiprocessing as mp
from multiprocessing.connection import Connection

import numpy as np
import pytest

from qcsac.sim import BatchSim

TIMEOUT_S = 60
ACTIONS = np.random.default_rng(0).uniform(-1, 1, (20, 8, 2)).astype(np.float32)


def run_in_child(sim: BatchSim, conn: Connection) -> None:
    try:
        inherited = np.stack([sim.step(a)[0] for a in ACTIONS])
        fresh = BatchSim(8, seed=5, threads=2)
        made_here = np.stack([fresh.step(a)[0] for a in ACTIONS])
        conn.send(("ok", inherited, made_here))
    except BaseException as e:
        conn.send(("error", repr(e), None))


@pytest.mark.skipif("fork" not in mp.get_all_start_methods(), reason="this platform cannot fork")
def test_forked_child_steps_inherited_and_new_batches() -> None:
    sim = BatchSim(8, seed=5, threads=2)
    for a in ACTIONS[:3]:
        sim.step(a)  # the pool's threads are running when the fork happens
    snapshot = sim.snapshot()
    parent_end, child_end = mp.get_context("fork").Pipe(duplex=False)
    child = mp.get_context("fork").Process(target=run_in_child, args=(sim, child_end))
    child.start()
    try:
        assert parent_end.poll(TIMEOUT_S), f"the forked child gave no answer within {TIMEOUT_S} s (deadlock?)"
        status, inherited, made_here = parent_end.recv()
    finally:
        child.join(TIMEOUT_S)
        if child.is_alive():
            child.kill()
    assert status == "ok", inherited
    assert child.exitcode == 0
    sim.restore(snapshot)
    np.testing.assert_array_equal(inherited, np.stack([sim.step(a)[0] for a in ACTIONS]))
    reference = BatchSim(8, seed=5)
    np.testing.assert_array_equal(made_here, np.stack([reference.step(a)[0] for a in ACTIONS]))
