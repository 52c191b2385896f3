"""The env alone, from a wheel: ``make wheel``'s abi3 wheel installs into a fresh venv with
neither torch nor a Rust toolchain, and there both gymnasium ids make, step and pass
gymnasium's ``check_env``, and a ``BatchSim`` runs a batch to its episodes' ends."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

USE = r"""
import importlib.util, numpy as np, gymnasium as gym
from gymnasium.utils.env_checker import check_env
import qcsac
from qcsac.sim import BatchSim, FirstEpisodes
assert importlib.util.find_spec("torch") is None, "torch must not be installed here"
for id_ in ("qcsac/OversteerAvoidance-v2", "qcsac/OversteerAvoidance-v3"):
    env = gym.make(id_)
    check_env(env.unwrapped)
    obs, _ = env.reset(seed=0)
    for _ in range(50):
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        if terminated or truncated:
            obs, _ = env.reset()
    assert obs.shape == (98,) and np.isfinite(obs).all()
sim = BatchSim(8, seed=0, benchmark="v3")
played = FirstEpisodes(sim, sim.reset(), lambda obs, t: np.zeros((8, 2), np.float32)).play()
assert (played.outcome != 0).all() and np.isfinite(played.returns).all()
print("env-only install works:", qcsac.__version__)
"""


@pytest.mark.slow
def test_the_env_installs_from_a_wheel_without_torch_or_rust(tmp_path: Path) -> None:
    maturin = Path(sys.executable).with_name("maturin")
    built = subprocess.run(
        [str(maturin), "build", "--release", "--out", str(tmp_path / "dist")],
        cwd=ROOT, capture_output=True, text=True, check=False, timeout=1500,
    )  # fmt: skip
    assert built.returncode == 0, built.stderr[-3000:]
    (wheel,) = (tmp_path / "dist").glob("qcsac-*-abi3-*.whl")
    venv = tmp_path / "fresh"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True, timeout=300)
    python = venv / "bin" / "python"
    # No Rust on PATH: cargo and rustc live under ~/.cargo/bin (or wherever they are found).
    rust = {str(Path(p).parent) for p in (shutil.which("cargo"), shutil.which("rustc")) if p}
    path = os.pathsep.join(d for d in os.environ["PATH"].split(os.pathsep) if d not in rust)
    env = {**os.environ, "PATH": path, "PIP_DISABLE_PIP_VERSION_CHECK": "1"}
    env.pop("PYTHONPATH", None)
    env.pop("VIRTUAL_ENV", None)
    assert shutil.which("cargo", path=path) is None and shutil.which("rustc", path=path) is None
    installed = subprocess.run(
        [str(python), "-m", "pip", "install", "--quiet", "--only-binary=:all:", str(wheel)],
        env=env, capture_output=True, text=True, check=False, timeout=900,
    )  # fmt: skip
    assert installed.returncode == 0, installed.stderr[-3000:]
    used = subprocess.run(
        [str(python), "-c", USE], env=env, cwd=tmp_path, capture_output=True, text=True, check=False, timeout=600
    )
    assert used.returncode == 0, used.stderr[-3000:]
    assert "env-only install works" in used.stdout
