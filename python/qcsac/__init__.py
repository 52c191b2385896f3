"""qcsac: learning-based oversteer control and collision avoidance (Lee & Kong).

The simulator is the Rust crate ``vehicle_sim`` behind ``qcsac.sim``; importing this
package registers the gymnasium env ``qcsac/OversteerAvoidance-v0``.
"""

from collections.abc import Callable
from pathlib import Path
from typing import Any

from qcsac.envs import ENV_ID, register_envs

__all__ = ["ENV_ID", "load_policy"]

register_envs()


def load_policy(path: str | Path) -> Callable[[Any], Any]:
    """A trained policy, deterministic: observations (N, 98) → actions (N, 2) (SPEC §9).

    ``path`` is a run directory, its ``policy.pt`` or its ``checkpoint.pt``. Imported
    lazily so that ``import qcsac`` (the gymnasium registration) does not load torch.
    """
    from qcsac.policy import load_policy as load

    return load(path)
