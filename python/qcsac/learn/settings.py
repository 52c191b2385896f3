"""Every hyperparameter of a training run, with the paper's values where it gives them.

The paper (section III, Algorithm 1) fixes the structure but few numbers; the rest are
the field's SAC defaults (Haarnoja et al. 2019, CleanRL, Stable-Baselines3).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any

from qcsac.run_folder import RunFolderError
from qcsac.sim import DEFAULT_BENCHMARK, check_benchmark, episode_steps, recorded_benchmark

METHODS = ("qcsac", "sac", "bcsac", "bc")
"""Learners: QC-SAC, SAC (no demonstrations), BC-SAC (SAC + λ·log π(a_E|s_E)), BC."""

ABLATIONS = ("full", "no-sddu", "no-qnfd", "none")
"""QC-SAC ablations of the paper's Fig. 7c: which of QNfD and SDDU are kept."""

PRECISIONS = ("fp32", "bf16")
"""Arithmetic of the networks' passes in a gradient step (docs/learners.md, Precision)."""

LOG_STD_BOUNDS = ("squash", "clip")
"""How the actor bounds log σ: ``squash``, smoothly into [−5, 2] (CleanRL's form; an
untrained actor starts at σ ≈ e^−1.5); ``clip``, a hard clip to [−20, 2] (Stable-Baselines3's;
σ ≈ 1 at the start). The "why" experiments' SAC baseline compares them (results/why-v2/)."""

SQUASH_CORRECTIONS = ("exact", "epsilon")
"""The tanh term of log π(a|s) = log N(u; μ, σ) − Σ log(1 − tanh²u): ``exact``, computed
from u in a form stable for any |u| (so a saturated action costs ever more entropy);
``epsilon``, Stable-Baselines3's log(1 − a² + 10⁻⁶) from the action a = tanh u, which is
bounded below by log 10⁻⁶ and has no gradient once a rounds to ±1 (a saturated, bang-bang
action costs at most −log 10⁻⁶ ≈ 13.8 nats per dimension). The SAC baseline experiment swaps it in."""

UPDATE_PATHS = ("eager", "fused", "compiled")
"""How a gradient step is computed (docs/learners.md, Update path): ``eager``, torch's
autograd over the networks' modules (every run before the field existed); ``fused``,
hand-derived gradients of the same losses (:mod:`qcsac.learn.fused`), equal to round-off;
``compiled``, the fused step compiled by inductor once the run is long enough."""


@dataclass
class TrainSettings:
    """A training run. Logged whole at the start of the run (``config.json``)."""

    benchmark: str = DEFAULT_BENCHMARK
    """The benchmark version trained on (its rules): ``v3`` for new work, ``v2`` for the paper's
    rule (Table I, Fig. 7). A run made before versions were named is v2's."""
    method: str = "qcsac"
    """Learner: one of :data:`METHODS`."""
    ablation: str = "full"
    """For QC-SAC: ``full`` (QNfD + SDDU), ``no-sddu``, ``no-qnfd`` or ``none``."""
    qnfd: bool | None = None
    """Train the critics on the RL batch ∪ a demonstration batch. None: from method/ablation."""
    sddu: bool | None = None
    """Append episodes that beat the demo set's mean return to it. None: from method/ablation."""
    fer: bool = True
    """Sample the replay buffer with the half-normal recency of Focused Experience Replay."""
    seed: int = 0
    """Seeds the networks, the sampling and the training scenarios."""
    episodes: int = 3000
    """Training episodes (completed, over all envs)."""
    num_envs: int = 1
    """Parallel envs; each env step gives one gradient step (update-to-data ratio 1)."""
    device: str = "cpu"
    """Torch device for the networks and batches."""
    precision: str = "fp32"
    """Arithmetic of the gradient step's network passes: ``fp32``, or ``bf16`` (bfloat16 matmuls and
    activations; weights, optimiser state, targets and losses stay fp32; acting stays fp32)."""
    update_path: str = "eager"
    """How the gradient step is computed: ``eager`` (autograd), ``fused`` (hand-derived gradients of
    the same losses, equal to round-off, faster on a CPU) or ``compiled`` (fused, compiled by torch's
    inductor after 30,000 steps, cached in data/cache/inductor); fused and compiled are fp32 only."""
    hidden: int = 256
    """Width of both hidden layers of the actor and of each critic."""
    log_std_bound: str = "squash"
    """How the actor bounds log σ: ``squash`` (smooth, into [−5, 2]) or ``clip`` (SB3's hard clip to [−20, 2])."""
    squash_correction: str = "exact"
    """The tanh term of log π: ``exact`` (stable in u = atanh a) or ``epsilon`` (SB3's log(1 − a² + 10⁻⁶))."""
    gamma: float = 0.99
    """Discount factor γ."""
    tau: float = 0.005
    """Polyak rate τ of the target critics."""
    lr: float = 3e-4
    """Adam learning rate of actor, critics and temperature."""
    batch_size: int = 256
    """Transitions per RL batch B_RL."""
    demo_batch_size: int = 256
    """Transitions per demonstration batch B_BC."""
    buffer_size: int = 300_000
    """Replay capacity D_RL (transitions); the oldest are overwritten."""
    learning_starts: int = 256
    """Env steps before the first gradient step (the buffer must hold one batch)."""
    target_entropy: float = -2.0
    """SAC v2's entropy target −|A|."""
    initial_alpha: float = 1.0
    """Initial temperature α."""
    bc_lambda: float = 0.1
    """BC-SAC's weight λ on −log π(a_E|s_E) (the paper gives none; 0.1 keeps the term
    comparable to the Q term early in training, see docs/learners.md)."""
    bc_action_clip: float = 0.997
    """BC-SAC: demonstration actions are clipped to ±this before log π(a_E|s_E): the
    tanh-squashed π has no density at ±1, where 15% of the built-in set's steering sits,
    and a clip at 1 − 1e-6 makes those few rows dominate the loss (chosen by a sweep on a
    held-out seed, results/v2-bcsac-clip)."""
    demo_term_scale: float = 1.0
    """QC-SAC and BC-SAC: a constant factor on the actor's demonstration term (QCO's C-weighted
    L1, BC-SAC's −λ·log π(a_E|s_E)); 1 leaves the loss as it is (experiment 4's arm scaled to
    parity with the SAC term, results/why-v2/04-qco-strength)."""
    grad_norms: bool = False
    """QC-SAC and BC-SAC: log each update's L2 norms of the actor's gradient from the SAC term
    alone and from the demonstration term alone (metrics.csv's ``actor_grad_sac`` and
    ``actor_grad_demo``, per-episode means); the update itself is unchanged."""
    fer_scale: float = 0.5
    """FER: the half-normal's σ as a share of the buffer's current size (smaller focuses
    harder on recent data)."""
    demos: str | None = None
    """Demonstration dataset path; None: the built-in set (made and cached on first use)."""
    demo_capacity: int = 100_000
    """Most transitions SDDU may add to the demonstration set; beyond it the oldest appended
    episodes leave first (the loaded demonstrations never do). About 0.8 kB each in memory."""
    eval_every: int = 100
    """Evaluate on the held-out scenarios every this many training episodes (0: never)."""
    eval_episodes: int = 50
    """Held-out scenarios per periodic evaluation."""
    checkpoint_every: int = 50
    """Write a checkpoint every this many training episodes (and on Ctrl-C or SIGTERM)."""
    status_every: int = 10
    """When stderr is not a terminal, print a status line every this many episodes (0: never)."""
    config: dict[str, Any] = field(default_factory=dict)
    """Simulator overrides (nested, as ``BatchSim.default_config()``)."""

    def __post_init__(self) -> None:
        check_benchmark(self.benchmark)
        if self.method not in METHODS:
            raise ValueError(f"method must be one of {METHODS}, got {self.method!r}")
        if self.ablation not in ABLATIONS:
            raise ValueError(f"ablation must be one of {ABLATIONS}, got {self.ablation!r}")
        if self.precision not in PRECISIONS:
            raise ValueError(f"precision must be one of {PRECISIONS}, got {self.precision!r}")
        if self.log_std_bound not in LOG_STD_BOUNDS:
            raise ValueError(f"log_std_bound must be one of {LOG_STD_BOUNDS}, got {self.log_std_bound!r}")
        if self.squash_correction not in SQUASH_CORRECTIONS:
            raise ValueError(f"squash_correction must be one of {SQUASH_CORRECTIONS}, got {self.squash_correction!r}")
        if self.update_path not in UPDATE_PATHS:
            raise ValueError(f"update_path must be one of {UPDATE_PATHS}, got {self.update_path!r}")
        if self.update_path != "eager" and self.precision != "fp32":
            raise ValueError(
                f"update_path {self.update_path} computes in fp32; precision {self.precision} needs update_path eager"
            )
        if self.ablation != "full" and self.method != "qcsac":
            raise ValueError("--ablation applies to qcsac; use --qnfd/--sddu for the other methods")
        if self.method == "bc" and self.qnfd:
            raise ValueError("QNfD trains critics; BC has none (the paper's Fig. 7b applies only SDDU to BC)")
        if not 0 <= self.seed < 2**64:
            raise ValueError(f"seed must be an integer in [0, 2**64), got {self.seed}")
        for name in ("episodes", "num_envs", "hidden", "batch_size", "demo_batch_size", "buffer_size"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be at least 1, got {getattr(self, name)}")
        if not 0.0 < self.gamma < 1.0:
            raise ValueError(f"gamma must be in (0, 1), got {self.gamma}")
        if not 0.0 < self.tau <= 1.0:
            raise ValueError(f"tau must be in (0, 1], got {self.tau}")
        if self.demo_capacity < 0:
            raise ValueError(f"demo_capacity must be at least 0, got {self.demo_capacity}")
        if self.demos is not None and not self.uses_demos:
            raise ValueError(
                f"--demos has no effect on {self.method} without --qnfd or --sddu (it uses no demonstrations)"
            )
        if self.buffer_size < self.batch_size and self.uses_critics:
            raise ValueError(
                f"buffer_size {self.buffer_size} cannot hold one batch of batch_size {self.batch_size}: "
                "no gradient step could ever be taken"
            )
        if self.learning_starts < 0:
            raise ValueError(f"learning_starts must be at least 0, got {self.learning_starts}")
        if self.uses_critics and self.learning_starts < self.batch_size:
            raise ValueError(
                f"learning_starts {self.learning_starts} is less than batch_size {self.batch_size}: the buffer "
                "must hold one batch before the first gradient step (raise --learning-starts with the batch)"
            )
        if self.uses_critics and self.learning_starts > self.buffer_size:
            raise ValueError(
                f"learning_starts {self.learning_starts} is beyond what buffer_size {self.buffer_size} can hold: "
                "no gradient step could ever be taken"
            )
        longest = self.longest_episode
        if self.learning_starts > self.episodes * longest:
            raise ValueError(
                f"learning_starts {self.learning_starts} is beyond the run's reach ({self.episodes} episodes of at "
                f"most {longest} steps): no gradient step could ever be taken"
            )
        if self.initial_alpha <= 0.0 or not math.isfinite(self.initial_alpha):
            raise ValueError(f"initial_alpha must be a positive number, got {self.initial_alpha}")
        for name in ("eval_every", "checkpoint_every", "status_every"):
            if getattr(self, name) < 0:
                raise ValueError(f"{name} must be at least 0 (0: never), got {getattr(self, name)}")
        if self.eval_every > 0 and self.eval_episodes < 1:
            raise ValueError(f"eval_episodes must be at least 1 when eval_every is set, got {self.eval_episodes}")
        if not 0.0 < self.bc_action_clip < 1.0:
            raise ValueError(f"bc_action_clip must be in (0, 1), got {self.bc_action_clip}")
        if self.fer_scale <= 0.0:
            raise ValueError(f"fer_scale must be > 0, got {self.fer_scale}")
        if self.demo_term_scale <= 0.0 or not math.isfinite(self.demo_term_scale):
            raise ValueError(f"demo_term_scale must be a positive finite number, got {self.demo_term_scale}")
        for name, given, does in (
            ("demo_term_scale", self.demo_term_scale != 1.0, "scales"),
            ("grad_norms", self.grad_norms, "measures the gradient of"),
        ):
            if given and not self.has_demo_term:
                raise ValueError(
                    f"{name} {does} the actor's demonstration term; {self.method} has none (qcsac and bcsac do)"
                )
        if self.eager_only and self.update_path != "eager":
            one = len(self.eager_only) == 1
            raise ValueError(
                f"{', '.join(self.eager_only)} {'is' if one else 'are'} implemented on the eager update path only; "
                f"{'it needs' if one else 'they need'} update_path eager, got {self.update_path}"
            )

    @property
    def eager_only(self) -> tuple[str, ...]:
        """The settings given away from their defaults that only the eager update computes
        (the fused step's hand-derived gradients are those of the defaults)."""
        given = {
            "grad_norms": self.grad_norms,
            "demo_term_scale": self.demo_term_scale != 1.0,
            "log_std_bound": self.log_std_bound != "squash",
            "squash_correction": self.squash_correction != "exact",
        }
        return tuple(name for name, away in given.items() if away)

    @property
    def longest_episode(self) -> int:
        """Steps of the longest possible episode (``qcsac.sim.episode_steps``: 600 by default)."""
        return episode_steps(self.config or None)

    @property
    def uses_qco(self) -> bool:
        """QC-SAC's Q-compared BC term is in the actor loss."""
        return self.method == "qcsac"

    @property
    def has_demo_term(self) -> bool:
        """The actor loss adds a demonstration term to J_SAC (QC-SAC's QCO, BC-SAC's log π)."""
        return self.method in ("qcsac", "bcsac")

    @property
    def uses_qnfd(self) -> bool:
        """Critic batches include demonstration transitions."""
        if self.qnfd is not None:
            return self.qnfd
        return self.method == "qcsac" and self.ablation in ("full", "no-sddu")

    @property
    def uses_sddu(self) -> bool:
        """Good online episodes join the demonstration set."""
        if self.sddu is not None:
            return self.sddu
        return self.method == "qcsac" and self.ablation in ("full", "no-qnfd")

    @property
    def samples_demos(self) -> bool:
        """Each gradient step draws a demonstration batch B_BC (for the actor or the critics)."""
        return self.method in ("qcsac", "bcsac", "bc") or self.uses_qnfd

    @property
    def uses_demos(self) -> bool:
        """The run loads a demonstration set at all (SDDU alone grows one without sampling it)."""
        return self.samples_demos or self.uses_sddu

    @property
    def uses_critics(self) -> bool:
        """The method learns Q functions (everything but BC)."""
        return self.method != "bc"

    def to_dict(self) -> dict[str, Any]:
        """Plain data for ``config.json`` (switches resolved)."""
        out = dataclasses.asdict(self)
        out["resolved"] = {
            "qco": self.uses_qco,
            "qnfd": self.uses_qnfd,
            "sddu": self.uses_sddu,
            "fer": self.fer,
        }
        return out

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> TrainSettings:
        """Inverse of :meth:`to_dict`; a run saved before versions were named is v2's."""
        fields = {f.name for f in dataclasses.fields(cls)}
        values: dict[str, Any] = {k: v for k, v in data.items() if k in fields}
        values["benchmark"] = recorded_benchmark(data)
        return cls(**values)


RESUMABLE = ("episodes", "device", "eval_every", "eval_episodes", "checkpoint_every", "status_every")
"""Settings a resumed run may change: how long it runs, where and what it reports. Any
other difference from the saved run would make it a different run."""


def field_docs() -> dict[str, str]:
    """The docstring under each field of :class:`TrainSettings`, read from this file's source."""
    import ast
    import inspect
    import itertools
    import textwrap

    tree = ast.parse(textwrap.dedent(inspect.getsource(TrainSettings)))
    body = tree.body[0].body if isinstance(tree.body[0], ast.ClassDef) else []
    docs = {}
    for node, following in itertools.pairwise(body):
        if (
            isinstance(node, ast.AnnAssign)
            and isinstance(node.target, ast.Name)
            and isinstance(following, ast.Expr)
            and isinstance(following.value, ast.Constant)
            and isinstance(following.value.value, str)
        ):
            docs[node.target.id] = " ".join(following.value.value.split())
    return docs


def resume_settings(state: dict[str, Any], given: dict[str, Any]) -> TrainSettings:
    """The saved run's settings with the given :data:`RESUMABLE` ones; any other given
    value that differs from the saved run is an error naming it."""
    saved = TrainSettings.from_dict(state["settings"])
    conflicts = [
        f"{k} (saved {getattr(saved, k)!r}, given {v!r})"
        for k, v in given.items()
        if k not in RESUMABLE and getattr(saved, k) != v
    ]
    if conflicts:
        raise RunFolderError(
            "--resume continues the saved run; these differ from it: "
            + "; ".join(conflicts)
            + f" (only {', '.join(RESUMABLE)} may change)"
        )
    return dataclasses.replace(saved, **{k: v for k, v in given.items() if k in RESUMABLE})
