"""The Rust-backed simulator (docs/benchmark.md, interfaces): ``BatchSim``, its outcome codes and
defaults, the benchmark's versions (:func:`rules`), and :class:`FirstEpisodes`, the one loop
that plays each env's first episode.

Everything numeric about the benchmark lives in the Rust crate ``vehicle_sim``; this
module only names it for Python. ``default_config()`` is read from Rust, so no
benchmark number is written twice.
"""

from __future__ import annotations

import enum
import hashlib
import json
import math
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from qcsac._memory import check_fits
from qcsac._sim import (
    ACTION_SIZE,
    DEFAULT_BENCHMARK,
    GRIP_WINDOW,
    OBSERVATION_FIELDS,
    BatchSnapshot,
    benchmark_outcomes,
    benchmarks,
    outcome_names,
)
from qcsac._sim import REWARD_TERMS as _REWARD_TERMS
from qcsac._sim import BatchSim as _RustBatchSim

__all__ = [
    "ACTION_SIZE",
    "BENCHMARKS",
    "DEFAULT_BENCHMARK",
    "ENDINGS",
    "ENDING_LABELS",
    "GRIP_WINDOW",
    "OBSERVATION_SIZE",
    "OUTCOME_LABELS",
    "REWARD_TERMS",
    "UNNAMED_BENCHMARK",
    "Act",
    "BatchSim",
    "BatchSnapshot",
    "FirstEpisodeStep",
    "FirstEpisodes",
    "Obs",
    "Outcome",
    "Policy",
    "Rules",
    "benchmark_entry",
    "check_benchmark",
    "config_digest",
    "default_config",
    "episode_steps",
    "full_config",
    "recorded_benchmark",
    "rules",
]


ENV_BYTES = 4096
"""Memory an env of a batch takes with its share of the step's outputs, rounded up
(about 2.3 kB measured at 20,000 envs: tests/test_bad_input_errors.py)."""


def check_count(name: str, value: object) -> None:
    """A ValueError naming ``name`` for a negative count (Rust's unsigned ints would raise an
    OverflowError that names nothing); other mistakes are left to Rust's own messages."""
    if isinstance(value, int) and not isinstance(value, bool) and value < 0:
        raise ValueError(f"{name} must be at least 1, got {value}")


def check_num_envs(num_envs: object, what: str = "num_envs") -> None:
    """``num_envs`` (named ``what``) is a count this machine's memory holds as a batch."""
    check_count(what, num_envs)
    if isinstance(num_envs, int) and not isinstance(num_envs, bool):
        check_fits(f"{what} {num_envs}", num_envs * ENV_BYTES)


class _CheckedBatchSim(type):
    """``BatchSim(...)`` checks its counts in Python, then makes the Rust ``BatchSim``
    (a pyo3 class cannot be subclassed); ``isinstance`` and its static methods are the Rust class's."""

    def __call__(
        cls,
        num_envs: int,
        seed: int | None = None,
        config: Any = None,
        *,
        threads: int | None = None,
        benchmark: str | None = None,
    ) -> Any:
        check_num_envs(num_envs)
        check_count("threads", threads)
        return _RustBatchSim(num_envs, seed, config, threads=threads, benchmark=benchmark)

    def __instancecheck__(cls, instance: object) -> bool:
        return isinstance(instance, _RustBatchSim)

    def __getattr__(cls, name: str) -> Any:
        return getattr(_RustBatchSim, name)


if TYPE_CHECKING:
    from qcsac._sim import BatchSim
else:

    class BatchSim(metaclass=_CheckedBatchSim):
        __doc__ = _RustBatchSim.__doc__


Policy = Callable[[NDArray[np.float32]], NDArray[np.float32]]
"""What drives a ``BatchSim``: a batch of observations (N, obs_size) float32 → actions (N, 2)
float32. ``qcsac.load_policy`` returns one; ``qcsac.drivers`` holds the reference ones."""

REWARD_TERMS: tuple[str, ...] = tuple(_REWARD_TERMS)
"""Column names of ``info["reward_terms"]``: R_safe, R_prog, R_aux, R_term (docs/benchmark.md, reward and outcomes).
Read from Rust, as is :class:`Obs`."""


class Obs(enum.IntEnum):
    """Index of each observation entry (``obs[:, Obs.SIDE_SLIP]``); ``Obs.RAYS`` is the first
    of the ray distances. Named here for type checkers; the import fails if they ever
    disagree with Rust's ``vehicle_sim::observation::index``."""

    SIDE_SLIP = 0
    V_LONG = 1
    A_LONG = 2
    A_LAT = 3
    CROSS_TRACK = 4
    HEADING = 5
    YAW_RATE = 6
    STEER_WHEEL_ANGLE = 7
    RAYS = 8


OBSERVATION_SIZE: int = len(OBSERVATION_FIELDS) + int(BatchSim.default_config()["sensor"]["num_rays"])
"""Entries of an observation under the default config: the vehicle state, then one distance
per ray (``sensor.num_rays`` is a setting: a batch's own size is ``BatchSim.observation_size``)."""


class Outcome(enum.IntEnum):
    """How an episode stands after a step; the codes are the simulator's ``info["outcome"]``.
    ``NO_GRIP`` exists in benchmark v3 only (:func:`rules`)."""

    RUNNING = 0
    SUCCESS = 1
    COLLISION = 2
    OFFROAD = 3
    SPIN = 4
    TIMEOUT = 5
    STALLED = 6
    NO_GRIP = 7

    @property
    def label(self) -> str:
        """The lower-case name the simulator uses (``"collision"``)."""
        return self.name.lower()


def rate_command(wanted: Any, angle: Any, max_rate: float, gain: float, limit: float = 1.0) -> Any:
    """The steering-wheel rate action that turns the wheel from ``angle`` toward ``wanted``
    [rad]: gain·(wanted − angle)/max_rate, clipped to ±``limit`` (the action's range, or
    less). A gain of 1/control_dt (20 /s) reaches the wanted angle within one step where
    the actuator allows. The one law every scripted driver here steers with (the oracle,
    the demonstrator, the recorder's devices); scalars or arrays alike."""
    return np.clip(gain * (wanted - angle) / max_rate, -limit, limit)


OUTCOME_LABELS: tuple[str, ...] = tuple(o.label for o in sorted(Outcome))
"""``OUTCOME_LABELS[code]``: the label of each outcome code of ``info["outcome"]``."""
ENDINGS: tuple[Outcome, ...] = tuple(o for o in sorted(Outcome) if o is not Outcome.RUNNING)
"""The outcomes that end an episode of any version, in code order (``timeout`` truncates
the episode, the others terminate it); one version's are ``rules(benchmark).endings``."""
ENDING_LABELS: tuple[str, ...] = tuple(o.label for o in ENDINGS)
"""The labels of :data:`ENDINGS`."""

BENCHMARKS: tuple[str, ...] = tuple(benchmarks())
"""The benchmark versions this build runs, oldest first: ``("v2", "v3")``. A version is a
rule set, not a setting (docs/benchmark.md, versions): v2 is the paper's rule and the
benchmark of Table I and Fig. 7; v3 adds the grip window and is the one for new work
(:data:`DEFAULT_BENCHMARK`)."""
UNNAMED_BENCHMARK = "v2"
"""The version of whatever names none: runs, scores, label files and demonstrations written
before v3 existed were all made under v2's rules."""


def check_benchmark(benchmark: object) -> str:
    """``benchmark`` if it names a version this build runs; a ValueError naming it otherwise."""
    if benchmark not in BENCHMARKS:
        raise ValueError(f"benchmark must be one of {', '.join(BENCHMARKS)}, got {benchmark!r}")
    return str(benchmark)


def recorded_benchmark(record: Mapping[str, Any]) -> str:
    """The version a record (settings, a score, a dataset's provenance) was made under: its
    ``benchmark`` entry, checked, or v2 where it has none (:data:`UNNAMED_BENCHMARK`)."""
    return check_benchmark(record.get("benchmark", UNNAMED_BENCHMARK))


def benchmark_entry(benchmark: str) -> dict[str, str]:
    """What a record writes of its version: ``{"benchmark": ...}``, or nothing for v2, which
    records leave unsaid, so that a v2 record made now is the one made before versions were
    named, byte for byte (a demonstration set's file digest, a sweep's run name)."""
    return {} if check_benchmark(benchmark) == UNNAMED_BENCHMARK else {"benchmark": benchmark}


@dataclass(frozen=True)
class Rules:
    """What episodes of one benchmark version can end in (read from Rust): what a score
    counts and Table I's failure columns, so that a v2 score has no ``no_grip`` entry."""

    benchmark: str
    endings: tuple[Outcome, ...]
    """The outcomes that end an episode of this version, in code order."""

    @property
    def failures(self) -> tuple[Outcome, ...]:
        """The endings other than success, in code order: Table I's failure columns."""
        return tuple(o for o in self.endings if o is not Outcome.SUCCESS)

    @property
    def ending_labels(self) -> tuple[str, ...]:
        """The labels of :attr:`endings`."""
        return tuple(o.label for o in self.endings)

    @property
    def failure_labels(self) -> tuple[str, ...]:
        """The labels of :attr:`failures`."""
        return tuple(o.label for o in self.failures)


def rules(benchmark: str) -> Rules:
    """The :class:`Rules` of version ``benchmark`` (``"v2"``, ``"v3"``)."""
    names = benchmark_outcomes(check_benchmark(benchmark))
    return Rules(benchmark, tuple(Outcome[n.upper()] for n in names if n != Outcome.RUNNING.label))


Act = Callable[[NDArray[np.float32], int], Any]
"""What :class:`FirstEpisodes` steps with: the batch's observations and the step index
(0 for the first step after the reset) → actions (N, 2), converted to float32."""


@dataclass(frozen=True)
class FirstEpisodeStep:
    """One step of :class:`FirstEpisodes`, as it is taken."""

    t: int
    """Its index: 0 for the first step after the reset."""
    obs: NDArray[np.float32]
    """(N, obs_size) what the actions were chosen on."""
    actions: NDArray[np.float32]
    """(N, 2) what every env was stepped with."""
    reward: NDArray[np.float32]
    """(N,) each env's reward."""
    info: dict[str, Any]
    """``BatchSim.step``'s info (outcome, final_obs, reward_terms)."""
    running: NDArray[np.bool_]
    """(N,) the envs whose first episode this step continued (it was running before it)."""
    ended: NDArray[np.bool_]
    """(N,) the envs whose first episode this step ended."""


class FirstEpisodes:
    """Plays the first episode of every env of a just-reset ``sim`` (``obs``: what the
    reset returned) until each has ended, or for at most ``horizon`` steps; the one loop
    behind scoring, recording, the rollout table, the demonstrations and the oracle.

    Iterating takes one step per item and yields it (:class:`FirstEpisodeStep`); between
    items the batch may be asked about the step (``sim.scene(i, last_step=True)``).
    :meth:`play` takes every step. Every env steps each time, so ``act`` sees the whole
    batch: an env whose first episode ended drives on in its next one, uncounted. The
    tallies of the first episodes grow as it goes: ``outcome``, ``steps``, ``returns``
    (float64 sums of the float32 rewards) and ``final_obs``.
    """

    def __init__(self, sim: BatchSim, obs: NDArray[np.float32], act: Act, horizon: int | None = None) -> None:
        """Nothing is stepped before the first item."""
        n = sim.num_envs
        self.sim, self.obs, self._act, self.horizon = sim, obs, act, horizon
        self.t = 0
        """Steps taken."""
        self.outcome = np.zeros(n, dtype=np.int8)
        """(N,) each first episode's outcome code; 0 (running) while it runs, or where the horizon came first."""
        self.steps = np.zeros(n, dtype=np.int32)
        """(N,) steps each first episode took (so far)."""
        self.returns = np.zeros(n, dtype=np.float64)
        """(N,) each first episode's undiscounted return (so far)."""
        self.final_obs = np.zeros((n, sim.observation_size), dtype=np.float32)
        """(N, obs_size) the observation each first episode ended in (zeros while it runs)."""

    @property
    def running(self) -> NDArray[np.bool_]:
        """(N,) the envs whose first episode has not ended."""
        running: NDArray[np.bool_] = self.outcome == Outcome.RUNNING
        return running

    def __iter__(self) -> Iterator[FirstEpisodeStep]:
        while self.running.any() and (self.horizon is None or self.t < self.horizon):
            running, obs = self.running, self.obs
            actions = np.ascontiguousarray(self._act(obs, self.t), dtype=np.float32)
            self.obs, reward, _, _, info = self.sim.step(actions)
            ended = running & (info["outcome"] != Outcome.RUNNING)
            self.returns[running] += reward[running]
            self.steps[running] += 1
            self.outcome[ended] = info["outcome"][ended]
            self.final_obs[ended] = info["final_obs"][ended]
            step = FirstEpisodeStep(self.t, obs, actions, reward, info, running, ended)
            self.t += 1
            yield step

    def play(self) -> FirstEpisodes:
        """Takes every step; returns itself, its tallies complete."""
        for _ in self:
            pass
        return self


def default_config() -> dict[str, Any]:
    """The benchmark's full default settings (a fresh nested dict, safe to modify)."""
    return BatchSim.default_config()


def full_config(overrides: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """The full settings that ``overrides`` of :func:`default_config` make (validated by Rust;
    the same for every version: the version is not a setting)."""
    return BatchSim(1, seed=0, config=overrides, threads=1).config()


def episode_steps(config: Mapping[str, Any] | None = None) -> int:
    """The steps an episode lasts at most: it times out once its time reaches
    ``termination.timeout`` (to within 1e-9 s), one ``timing.control_dt`` a step; 600 by
    default. ``config`` holds overrides, or is already full."""
    full = full_config(config)
    timeout: float = full["termination"]["timeout"]
    control_dt: float = full["timing"]["control_dt"]
    return math.ceil((timeout - 1e-9) / control_dt)


def config_digest(config: Mapping[str, Any] | None = None, *, benchmark: str) -> str:
    """The one digest of what a simulator does: sha256 (hex) of the benchmark version and
    the full config (``config`` holds overrides, or is already full; None is the default).

    The version is in it because rules are not settings: the same config scores
    differently on v2 and v3. Run provenance, oracle labels, their cache and the
    built-in demonstrations all name a simulator by this digest.
    """
    body = {"benchmark": check_benchmark(benchmark), "config": full_config(config)}
    return hashlib.sha256(json.dumps(body, sort_keys=True).encode()).hexdigest()


def _check_against_rust() -> None:
    """Fails the import if ``Outcome`` or ``Obs`` ever disagree with the simulator's."""
    names = outcome_names()
    ours = [o.label for o in sorted(Outcome)]
    if DEFAULT_BENCHMARK not in BENCHMARKS or UNNAMED_BENCHMARK not in BENCHMARKS:
        raise ImportError(
            f"the simulator runs benchmarks {BENCHMARKS}, not {DEFAULT_BENCHMARK} and {UNNAMED_BENCHMARK}"
        )
    if names != ours:
        raise ImportError(f"qcsac.sim.Outcome {ours} does not match the simulator's outcomes {names}")
    fields = [o.name.lower() for o in sorted(Obs)]
    if fields != [*OBSERVATION_FIELDS, "rays"]:
        raise ImportError(f"qcsac.sim.Obs {fields} does not match the simulator's observation {OBSERVATION_FIELDS}")


_check_against_rust()
