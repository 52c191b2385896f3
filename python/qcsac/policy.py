"""Loading a trained policy for deployment: ``qcsac.load_policy(path)``.

Two kinds of file give the same deterministic callable, observations (N, 98) float32 →
actions (N, 2) float32: a run of ``qcsac.train`` (its directory, ``policy.pt`` or
``checkpoint.pt``; π's mean action) and a Stable-Baselines3 model saved with
``model.save("x.zip")`` (``model.predict(obs, deterministic=True)``), so
``qcsac.evaluate`` and ``qcsac.render`` score and show either, on the benchmark version
the policy was trained on (:func:`trained_benchmark`) unless told otherwise.
"""

from __future__ import annotations

import importlib
import json
import zipfile
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from qcsac._io import warn
from qcsac.extras import require
from qcsac.run_folder import CHECKPOINT, policy_path
from qcsac.sim import BatchSim, check_benchmark, recorded_benchmark

if TYPE_CHECKING:
    from qcsac.learn.networks import Actor

Policy = Callable[[np.ndarray], np.ndarray]


def load_actor(path: str | Path) -> Actor:
    """The actor of a run directory, a ``policy.pt`` or a ``checkpoint.pt``."""
    require("torch", "train", "Loading a qcsac policy")
    from qcsac.learn import checkpoint
    from qcsac.learn.networks import Actor

    p = policy_file(path)
    state = checkpoint.load(p)
    if state.get("updates") == 0:
        warn(f"{p}: an untrained actor (its run took no gradient step)")
    if "actor" in state:
        weights = state["actor"]
    elif "learner" in state:
        weights = state["learner"]["actor"]
    else:
        raise ValueError(f"{p} holds no policy")
    observation_size, action_size, hidden = actor_shape(state)
    actor = Actor(observation_size, action_size, hidden, obs_scale=weights["scaler.scale"].numpy())
    actor.load_state_dict(weights)
    actor.eval()
    return actor


def actor_shape(state: dict[str, Any]) -> tuple[int, int, int]:
    """The actor's observation size, action size and hidden width, as its file records them.

    A ``policy.pt`` records all three (every policy in results/ does). A ``checkpoint.pt``
    records the run's settings: the width, and the simulator overrides whose batch the
    actor observed, which give the sizes.
    """
    if "actor" in state:
        return int(state["observation_size"]), int(state["action_size"]), int(state["hidden"])
    settings = state["settings"]
    sim = BatchSim(1, seed=0, config=settings.get("config") or None, threads=1)
    return sim.observation_size, sim.action_size, int(settings["hidden"])


SB3_SUMMARY = "summary.json"
"""What ``qcsac.bench.sb3_sac`` writes beside its ``model.zip``: the run's summary, its benchmark version included."""


def trained_benchmark(path: str | Path) -> str | None:
    """The benchmark version the policy at ``path`` was trained on, as its files record it:
    a qcsac policy's settings (which name v2 by omission when written before versions were
    named), or the summary ``qcsac.bench.sb3_sac`` writes beside its model zip, where it names
    one; None where nothing records it (another SB3 zip)."""
    p = Path(path)
    if p.is_file() and is_sb3_zip(p):
        summary = p.with_name(SB3_SUMMARY)
        if not summary.is_file():
            return None
        recorded = json.loads(summary.read_text())
        return recorded_benchmark(recorded) if "benchmark" in recorded else None
    require("torch", "train", "Loading a qcsac policy")
    from qcsac.learn import checkpoint

    return recorded_benchmark(checkpoint.load(policy_file(p))["settings"])


def scoring_benchmark(path: str | Path, asked: str | None, trained: str | None) -> str:
    """The version to score the policy at ``path`` on: ``asked``, else ``trained``, the one it was
    trained on (:func:`trained_benchmark`); a ValueError saying to name one where neither is known."""
    if asked is not None:
        return check_benchmark(asked)
    if trained is None:
        raise ValueError(f"{path} does not record the benchmark version it was trained on: name it with --benchmark")
    return trained


def policy_file(path: str | Path) -> Path:
    """The file a policy is read from: a run directory's ``policy.pt``, else ``path`` itself."""
    p = policy_path(Path(path))
    if not p.is_file():
        saved = Path(path) / CHECKPOINT
        hint = f"; {saved} holds the run's actor: evaluate that file" if saved.is_file() else ""
        raise FileNotFoundError(f"no policy at {p}{hint}")
    return p


def is_sb3_zip(path: Path) -> bool:
    """True for a Stable-Baselines3 model zip (its ``data`` member), not a torch file (a zip too)."""
    if not zipfile.is_zipfile(path):
        return False
    with zipfile.ZipFile(path) as z:
        return "data" in z.namelist()


def load_policy(path: str | Path) -> Policy:
    """A deterministic policy: observations (N, obs_size) → actions (N, 2), float32.

    ``path`` is a qcsac run directory, ``policy.pt`` or ``checkpoint.pt`` (π's mean), or
    a Stable-Baselines3 ``.zip`` (its deterministic prediction).
    """
    p = Path(path)
    if not p.exists():
        raise FileNotFoundError(f"no policy at {p}")
    if p.is_file() and is_sb3_zip(p):
        return load_sb3_policy(p)
    require("torch", "train", "Loading a qcsac policy")
    import torch

    actor = load_actor(p)
    size = actor.scaler.scale.shape[0]

    @torch.no_grad()
    def policy(obs: np.ndarray) -> np.ndarray:
        x = np.asarray(obs, dtype=np.float32)
        _check_shape(x, size)
        return actor.mean_action(torch.from_numpy(x)).numpy()

    return policy


def sb3_algorithm(path: str | Path) -> type[Any]:
    """The SB3 (or sb3-contrib) algorithm class that saved the model zip at ``path``.

    Off-policy algorithms have their own policy module (``stable_baselines3.sac.policies``);
    PPO and A2C share ``stable_baselines3.common.policies`` and are told apart by PPO's
    ``clip_range``.
    """
    try:
        with zipfile.ZipFile(path) as archive:
            data = json.loads(archive.read("data"))
        module = str(data["policy_class"]["__module__"])
    except (KeyError, ValueError, zipfile.BadZipFile) as err:
        raise ValueError(f"{path}: not a Stable-Baselines3 model zip ({err})") from err
    package, _, rest = module.partition(".")
    name = rest.split(".")[0]
    if package not in ("stable_baselines3", "sb3_contrib") or not name:
        raise ValueError(f"{path}: saved by {module}, not a Stable-Baselines3 algorithm")
    if name == "common":
        name = "ppo" if "clip_range" in data else "a2c"
    algorithms = importlib.import_module(f"{package}.{name}")
    for attribute in dir(algorithms):
        if attribute.lower() == name:
            cls: type[Any] = getattr(algorithms, attribute)
            return cls
    raise ValueError(f"{path}: no algorithm class in {package}.{name}")


VEC_NORMALIZE = "vecnormalize.pkl"
"""Where a model trained under ``VecNormalize`` keeps its statistics: beside the zip (RL Zoo's convention)."""


def vec_normalize_stats(path: Path) -> Any:
    """The ``VecNormalize`` saved beside the model zip, or None. Its observation statistics
    must be applied to score the model: without them it sees other inputs than it learned on."""
    stats = path.with_name(VEC_NORMALIZE)
    if not stats.is_file():
        return None
    import pickle

    with stats.open("rb") as f:
        vec = pickle.load(f)
    if not hasattr(vec, "obs_rms") or not hasattr(vec, "clip_obs"):
        raise ValueError(f"{stats}: not a VecNormalize saved with VecNormalize.save")
    return vec


def load_sb3_policy(path: str | Path) -> Policy:
    """A Stable-Baselines3 model zip as a deterministic batched policy; a ``vecnormalize.pkl``
    beside it (``VecNormalize.save``) normalises the observations as in training."""
    require("stable_baselines3", "dev", "Loading a Stable-Baselines3 model")
    model = sb3_algorithm(path).load(str(path), device="cpu")
    shape = model.observation_space.shape
    if shape is None or len(shape) != 1:
        raise ValueError(f"{path}: the model observes {shape}, not flat observations")
    size = int(shape[0])
    vec = vec_normalize_stats(Path(path))

    def policy(obs: np.ndarray) -> np.ndarray:
        x = np.asarray(obs, dtype=np.float32)
        _check_shape(x, size)
        if vec is not None and vec.norm_obs:
            rms = vec.obs_rms
            x = np.clip((x - rms.mean) / np.sqrt(rms.var + vec.epsilon), -vec.clip_obs, vec.clip_obs)
            x = x.astype(np.float32)
        actions, _ = model.predict(x, deterministic=True)
        return np.clip(np.asarray(actions, dtype=np.float32).reshape(x.shape[0], -1), -1.0, 1.0)

    return policy


def _check_shape(x: np.ndarray, size: int) -> None:
    if x.ndim != 2 or x.shape[1] != size:
        raise ValueError(f"observations must have shape (N, {size}), got {x.shape}")
