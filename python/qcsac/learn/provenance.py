"""What produced a run, for its ``config.json``: the settings, versions, the git revision
with a dirty flag, the CPU and its bf16 capability, torch's threads, train's precision
check and update-path check, and digests of the simulator config and the demo set. Each resume appends the
versions and hardware it ran on (``qcsac.run_folder.record_resume``)."""

from __future__ import annotations

import platform
import subprocess
import sys
from pathlib import Path
from typing import Any

from qcsac._io import file_digest
from qcsac.demos.dataset import DemoDataset
from qcsac.learn.hardware import capability
from qcsac.learn.settings import TrainSettings
from qcsac.sim import config_digest


def _git(*args: str) -> str | None:
    try:
        return subprocess.run(
            ["git", *args], capture_output=True, text=True, check=True, cwd=Path(__file__).parent
        ).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return None


def versions() -> dict[str, Any]:
    """Versions of what produced a run, the git revision of the checkout and whether it
    had uncommitted changes (``git_dirty``; None outside a git checkout)."""
    import gymnasium
    import numpy
    import torch

    rev = _git("rev-parse", "HEAD")
    status = _git("status", "--porcelain", "--untracked-files=no") if rev is not None else None
    return {
        "python": sys.version.split()[0],
        "platform": platform.platform(),
        "torch": torch.__version__,
        "numpy": numpy.__version__,
        "gymnasium": gymnasium.__version__,
        "git_revision": rev or "unknown",
        "git_dirty": None if status is None else bool(status),
    }


def hardware(
    threads: int, precision_check: dict[str, Any] | None = None, update_path_check: dict[str, Any] | None = None
) -> dict[str, Any]:
    """The CPU, torch's view of its bf16 capability, the threads, and train's precision check
    and update-path check (``--update-path auto``; the key only where it ran)."""
    out = capability() | {"torch_threads": threads, "precision_check": precision_check}
    if update_path_check is not None:
        out["update_path_check"] = update_path_check
    return out


def demo_source(path: Path, data: DemoDataset) -> dict[str, str]:
    """Where a run's demonstrations came from: the path (or Minari id) as given and a sha256.

    A ``.npz`` file is digested byte for byte (``sha256sum`` gives the same). A Minari
    dataset's HDF5 bytes vary between exports of the same data, so it gets the content
    digest of the arrays it loads to (:meth:`qcsac.demos.DemoDataset.content_digest`)."""
    if path.is_file():
        return {"demo_set_path": str(path), "demo_set_sha256": file_digest(path), "demo_set_digest_of": "file"}
    return {"demo_set_path": str(path), "demo_set_sha256": data.content_digest(), "demo_set_digest_of": "content"}


def run_provenance(
    settings: TrainSettings,
    threads: int,
    precision_check: dict[str, Any] | None,
    sim_config: dict[str, Any],
    demos_from: dict[str, str] | None,
    update_path_check: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """A new run's ``config.json`` (``demos_from``: :func:`demo_source`, None without demonstrations)."""
    return {
        "settings": settings.to_dict(),
        "versions": versions(),
        "hardware": hardware(threads, precision_check, update_path_check),
        "digests": {
            "sim_config_sha256": config_digest(sim_config, benchmark=settings.benchmark),
            **(demos_from or {"demo_set_sha256": None, "demo_set_path": None}),
        },
    }


def resume_provenance(threads: int) -> dict[str, Any]:
    """What a resume appends to ``config.json``: what it runs on."""
    return {"versions": versions(), "hardware": hardware(threads)}
