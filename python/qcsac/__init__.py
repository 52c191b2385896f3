"""qcsac: learning-based oversteer control and collision avoidance (Lee & Kong).

The simulator is the Rust crate ``vehicle_sim`` behind ``qcsac.sim``; importing this
package registers the gymnasium envs ``qcsac/OversteerAvoidance-v3`` (new work) and
``-v2`` (the paper's rule). It needs neither torch nor any optional package: learning,
video, Minari and the driving recorder are extras (``pip install 'qcsac[train]'`` …).
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

from qcsac._version import __version__
from qcsac.envs import ENV_ID, register_envs

__all__ = ["ENV_ID", "__version__", "load_policy"]

register_envs()


def load_policy(path: str | Path) -> Callable[[Any], Any]:
    """A trained policy, deterministic: observations (N, 98) → actions (N, 2).

    ``path`` is a run directory, its ``policy.pt`` or ``checkpoint.pt``, or a
    Stable-Baselines3 model ``.zip``. Imported lazily so that ``import qcsac`` (the
    gymnasium registration) does not load torch.
    """
    from qcsac.policy import load_policy as load

    return load(path)
