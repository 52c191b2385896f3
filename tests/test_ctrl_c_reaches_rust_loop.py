"""Ctrl-C reaches a Python loop that spends nearly all its time inside Rust steps with the
GIL released: the process stops with KeyboardInterrupt within seconds."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap

import pytest

SCRIPT = textwrap.dedent(
    """
    import signal
    # A shell starting a job in the background without job control (`cmd &` in a script,
    # as nohup runs are) makes it ignore SIGINT, and the child inherits that: Python then
    # installs no KeyboardInterrupt handler. Restore it, as a terminal's foreground job has.
    signal.signal(signal.SIGINT, signal.default_int_handler)
    import numpy as np
    from qcsac.sim import BatchSim
    sim = BatchSim(512, seed=0)
    actions = np.zeros((512, 2), dtype=np.float32)
    sim.step(actions)
    print("stepping", flush=True)
    while True:
        sim.step(actions)
    """
)


@pytest.mark.skipif(os.name != "posix", reason="SIGINT delivery as on a terminal")
def test_sigint_interrupts_a_long_stepping_loop() -> None:
    proc = subprocess.Popen([sys.executable, "-c", SCRIPT], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert proc.stdout is not None
        assert proc.stdout.readline().strip() == "stepping"
        proc.send_signal(signal.SIGINT)
        _, stderr = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode != 0
    assert "KeyboardInterrupt" in stderr
