"""The package stands alone: the env imports and runs without torch, every extra and console
script is declared, the version comes from the package metadata, and the licence is shipped."""

from __future__ import annotations

import importlib
import importlib.metadata
import importlib.util
import re
import subprocess
import sys
from pathlib import Path

import pytest

import qcsac

tomllib = pytest.importorskip("tomllib")  # Python 3.11+

ROOT = Path(__file__).resolve().parents[1]
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())

BLOCK_TORCH = """
import sys
class Refuse:
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in ("torch", "tensorboard", "stable_baselines3"):
            raise ImportError(f"{name} is blocked")
        return None
sys.meta_path.insert(0, Refuse())
"""


@pytest.mark.slow
def test_env_runs_without_torch(tmp_path: Path) -> None:
    script = (
        BLOCK_TORCH
        + f"""
import gymnasium as gym, numpy as np
import qcsac
from qcsac.recording import record_episode
from qcsac.drivers import zero_policy
env = gym.make(qcsac.ENV_ID, render_mode="rgb_array")
env.reset(seed=0)
env.step(env.action_space.sample())
assert env.render().ndim == 3
envs = gym.make_vec(qcsac.ENV_ID, 2, vectorization_mode="vector_entry_point")
envs.reset(seed=0)
record_episode(zero_policy, {str(tmp_path / "e.gif")!r}, seed=0)
import qcsac.demos
assert not any(m.split(".")[0] == "torch" for m in sys.modules)
try:
    qcsac.load_policy({str(ROOT / "results")!r})
except ImportError as err:
    assert "qcsac[train]" in str(err), err
else:
    raise AssertionError("loading a qcsac policy without torch must say which extra brings it")
print("ok")
"""
    )
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "ok"


def test_version_is_the_package_metadata() -> None:
    assert qcsac.__version__ == importlib.metadata.version("qcsac") == PYPROJECT["project"]["version"]


def test_licence() -> None:
    text = (ROOT / "LICENSE").read_text()
    assert text.startswith("MIT License") and "2026 qcsac contributors" in text
    assert PYPROJECT["project"]["license"] == {"text": "MIT"}


def names(requirements: list[str]) -> set[str]:
    return {re.split(r"[\s<>=!~\[;]", r, maxsplit=1)[0].lower() for r in requirements}


def test_extras() -> None:
    extras = {k: names(v) for k, v in PYPROJECT["project"]["optional-dependencies"].items()}
    core = names(PYPROJECT["project"]["dependencies"])
    assert not core & {"torch", "tensorboard", "pygame", "minari", "stable-baselines3"}
    assert extras["train"] == {"torch", "tensorboard"}
    assert extras["drive"] == {"pygame"}
    assert "minari" in extras["minari"]
    assert {"imageio-ffmpeg", "moviepy"} <= extras["video"]
    assert extras["study"] == {"matplotlib", "rliable", "scipy", "ray", "pandas"}
    others = set().union(*(v for k, v in extras.items() if k != "dev"))
    assert others <= extras["dev"], "dev holds every extra"
    assert {"pytest", "mypy", "ruff", "commonroad-vehicle-models"} <= extras["dev"]
    assert "commonroad-vehicle-models==3.0.2" in PYPROJECT["project"]["optional-dependencies"]["dev"]
    assert "--extras dev" in (ROOT / "Makefile").read_text(), "make install brings everything make test needs"


def test_console_scripts() -> None:
    scripts = PYPROJECT["project"]["scripts"]
    assert set(scripts) == {
        f"qcsac-{n}"
        for n in (
            "train",
            "evaluate",
            "demos",
            "render",
            "rollout",
            "bench",
            "drive",
            "oracle",
            "audit",
            "sweep",
            "study",
        )
    }
    for name, target in scripts.items():
        module, _, function = target.partition(":")
        if name == "qcsac-drive" and importlib.util.find_spec("pygame") is None:
            continue
        assert callable(getattr(importlib.import_module(module), function)), name


def test_modules_stand_alone() -> None:
    """No module sends the reader to a document outside the project."""
    for path in sorted((ROOT / "python" / "qcsac").rglob("*.py")):
        assert "SPEC" not in path.read_text(), path
