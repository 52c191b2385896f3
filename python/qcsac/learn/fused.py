"""The gradient step with hand-derived gradients (``update_path="fused"``, docs/learners.md).

The same losses, gradients, optimiser steps and noise draws as :meth:`Learner.update`
(``update_path="eager"``), to floating-point round-off (``tests/test_fused_update.py``),
computed without autograd. What that removes, measured at width 128 (docs/learners.md):

- the autograd graph: no backward nodes, saved-tensor bookkeeping or gradient zeroing, and
  the chain rule through the squashing and the log-density is a handful of fused formulas
  (d log π/d pre = 2·tanh(pre) instead of softplus's backward, and so on);
- passes: the actor runs once per step, on s′ of the critic batch, the actor batch (and
  BC-SAC's demonstrations) together; the actor's weights do not change between its uses;
- work autograd does for nothing: the actor loss reaches the frozen critics only through
  B_RL's rows (QCO's weight C is a constant), so their backward runs on those rows alone,
  and of the critics' first layer only the action columns' input gradient is formed;
- ReLU in place on the layer outputs, whose backward masks by the kept output.

Like the eager step in fp32, the passes read the fp32 parameters; the bf16 copies are the
eager path's (``precision="bf16"`` requires ``update_path="eager"``).

``update_path="compiled"`` is this step with its two phases (critic, actor; no autograd and
no optimiser in them) compiled by inductor (:class:`Phases`), which fuses the elementwise
work between the matmuls into a few C++ loops and calls the matmuls directly. It compiles
only once a run has taken :data:`COMPILE_AFTER` steps, so a short run never waits for it;
the compiled code is cached in ``data/cache/inductor`` (:func:`qcsac._cache.cache_dir`),
so a later run with the same shapes compiles after :data:`WARM_COMPILE_AFTER` steps, in seconds.
"""

from __future__ import annotations

import hashlib
import os
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any, NamedTuple, Protocol

import torch

from qcsac._cache import cache_dir
from qcsac.learn.networks import LOG_STD_MAX, LOG_STD_MIN, Actor, TwinCritic, gaussian_log_prob, tanh_log_det
from qcsac.learn.qco import q_compared_weight
from qcsac.learn.qnfd import critic_batch
from qcsac.learn.settings import TrainSettings
from qcsac.learn.transitions import Batch

COMPILE_AFTER = 60_000
"""Fused steps a ``compiled`` run takes before it compiles when this step's shapes were never
compiled here (counted per process): by then the fused path has saved more time over eager
(1.2–1.4×: at width 128 about 290 s from a quiet core's 53.6 updates/s) than the slowest
compile without a cache measured (53–216 s on the EPYC under load), so compiling never
makes a run slower than eager."""
WARM_COMPILE_AFTER = 2_000
"""The same once a run with the same shapes compiled here: the compile then loads from the
cache in ~5 s, which 2,000 fused steps have saved over eager."""
# Inductor reads its cache folder once, from the environment, when torch._dynamo is first
# imported (the fused Adam's first step does): so it is named here, at import, unless given.
os.environ.setdefault("TORCHINDUCTOR_CACHE_DIR", str(cache_dir() / "inductor"))
_HALF_RANGE = 0.5 * (LOG_STD_MAX - LOG_STD_MIN)
_relu_backward = torch.ops.aten.threshold_backward


class Parts(Protocol):
    """What the fused step reads and writes of a learner (:class:`qcsac.learn.learner.Learner`)."""

    @property
    def settings(self) -> TrainSettings: ...
    @property
    def actor(self) -> Actor: ...
    @property
    def critic(self) -> TwinCritic: ...
    @property
    def critic_target(self) -> TwinCritic: ...
    @property
    def log_alpha(self) -> torch.Tensor: ...
    @property
    def actor_optim(self) -> torch.optim.Optimizer: ...
    @property
    def critic_optim(self) -> torch.optim.Optimizer: ...
    @property
    def alpha_optim(self) -> torch.optim.Optimizer: ...
    @property
    def generator(self) -> torch.Generator: ...


class _ActorPass(NamedTuple):
    """One forward of the actor with what its backward needs, all rows."""

    obs: torch.Tensor  # the observations, as given
    x: torch.Tensor  # scaled
    h1: torch.Tensor
    h2: torch.Tensor
    mean: torch.Tensor
    log_std: torch.Tensor
    squash: torch.Tensor  # tanh of the raw log-std output


class _CriticPass(NamedTuple):
    """One forward of both critics: the input and both hidden layers, (2, rows, ·)."""

    x: torch.Tensor  # (rows, obs + act), shared by both critics
    h1: torch.Tensor
    h2: torch.Tensor
    q: torch.Tensor  # (2, rows)


def _actor_forward(actor: Actor, obs: torch.Tensor) -> _ActorPass:
    w1, b1, w2, b2, wh, bh = actor.parameters()
    x = obs / actor.scaler.scale
    h1 = torch.addmm(b1, x, w1.t()).clamp_min_(0.0)
    h2 = torch.addmm(b2, h1, w2.t()).clamp_min_(0.0)
    mean, raw = torch.addmm(bh, h2, wh.t()).chunk(2, dim=-1)
    squash = torch.tanh(raw)
    log_std = LOG_STD_MIN + _HALF_RANGE * (squash + 1.0)
    return _ActorPass(obs, x, h1, h2, mean, log_std, squash)


def _actor_grads(
    actor: Actor, p: _ActorPass, rows: slice, g_mean: torch.Tensor, g_log_std: torch.Tensor
) -> list[torch.Tensor]:
    """The actor's gradients (in :meth:`parameters` order) from those of its mean and log-std on ``rows``."""
    _, _, w2, _, wh, _ = actor.parameters()
    g_raw = g_log_std.mul_(_HALF_RANGE * (1.0 - p.squash[rows].square()))
    g_out = torch.cat([g_mean, g_raw], dim=-1)
    h1, h2 = p.h1[rows], p.h2[rows]
    g2 = _relu_backward(g_out @ wh, h2, 0.0)
    g1 = _relu_backward(g2 @ w2, h1, 0.0)
    return [g1.t() @ p.x[rows], g1.sum(0), g2.t() @ h1, g2.sum(0), g_out.t() @ h2, g_out.sum(0)]


def _critic_forward(critic: TwinCritic, obs: torch.Tensor, action: torch.Tensor) -> _CriticPass:
    (w1, w2, w3), (b1, b2, b3) = critic.weights, critic.biases
    x = torch.cat([obs / critic.scaler.scale, action], dim=-1)
    h1 = torch.baddbmm(b1, x.unsqueeze(0).expand(2, -1, -1), w1).clamp_min_(0.0)
    h2 = torch.baddbmm(b2, h1, w2).clamp_min_(0.0)
    # The one-column head as two matrix-vector products: a batched matmul with one output
    # column takes a slow path (~5× the time of two ``addmv`` on the EPYC).
    q = torch.stack([torch.addmv(b3[i, 0], h2[i], w3[i, :, 0]) for i in range(2)])
    return _CriticPass(x, h1, h2, q)


def _critic_grads(critic: TwinCritic, p: _CriticPass, g_q: torch.Tensor) -> list[torch.Tensor]:
    """The critics' gradients (in :meth:`parameters` order) from those of their Q values, (2, rows)."""
    _, w2, w3 = critic.weights
    g3 = g_q.unsqueeze(-1)
    g2 = _relu_backward(g3 * w3.transpose(1, 2), p.h2, 0.0)
    g1 = _relu_backward(torch.bmm(g2, w2.transpose(1, 2)), p.h1, 0.0)
    head = torch.stack([torch.mv(p.h2[i].t(), g_q[i]) for i in range(2)]).unsqueeze(-1)
    weights = [torch.matmul(p.x.t(), g1), torch.bmm(p.h1.transpose(1, 2), g2), head]
    return [*weights, g1.sum(1, keepdim=True), g2.sum(1, keepdim=True), g3.sum(1, keepdim=True)]


def _min_q_action_grad(critic: TwinCritic, p: _CriticPass, rows: slice, g_min: torch.Tensor, act: int) -> torch.Tensor:
    """d/da of Σ g_min·min(Q_1, Q_2) over ``rows``, the critics held fixed, (rows, act):
    only the first layer's action columns are multiplied back."""
    w1, w2, w3 = critic.weights
    which = p.q[:, rows].argmin(dim=0, keepdim=True)
    g_q = torch.zeros_like(p.q[:, rows]).scatter_(0, which, g_min.unsqueeze(0))
    g2 = _relu_backward(g_q.unsqueeze(-1) * w3.transpose(1, 2), p.h2[:, rows], 0.0)
    g1 = _relu_backward(torch.bmm(g2, w2.transpose(1, 2)), p.h1[:, rows], 0.0)
    return torch.bmm(g1, w1[:, -act:, :].transpose(1, 2)).sum(0)


def _sample(p: _ActorPass, rows: slice, noise: torch.Tensor) -> tuple[torch.Tensor, ...]:
    """Std, action and log π of a reparameterised sample on ``rows`` (as ``Actor.sample``)."""
    mean, log_std = p.mean[rows], p.log_std[rows]
    std = log_std.exp()
    pre = mean + std * noise
    action = torch.tanh(pre)
    return std, action, gaussian_log_prob(noise, log_std) - tanh_log_det(pre)


_PLAIN_ADAM = {"amsgrad": False, "weight_decay": 0.0, "maximize": False, "fused": True, "decoupled_weight_decay": False}


def _step(*optimizers: torch.optim.Optimizer) -> None:
    """The optimisers' steps as one call of the fused Adam kernel that ``Adam.step`` calls
    (the same arithmetic: one step more, then the kernel), without its Python bookkeeping.
    An optimiser's first step (no state yet) or a group of other settings takes ``step()``."""
    lists: tuple[list[torch.Tensor], ...] = ([], [], [], [], [])
    hyper = None
    for optimizer in optimizers:
        for group in optimizer.param_groups:
            states = [optimizer.state.get(p) for p in group["params"]]
            key = (group["lr"], *group["betas"], group["eps"])
            plain = all(group.get(k, v) == v for k, v in _PLAIN_ADAM.items())
            if not plain or not all(states) or hyper not in (None, key) or isinstance(group["lr"], torch.Tensor):
                optimizer.step()
                continue
            hyper = key
            for p, state in zip(group["params"], states):
                assert state is not None
                for out, value in zip(lists, (p, p.grad, state["exp_avg"], state["exp_avg_sq"], state["step"])):
                    out.append(value)
    if hyper is None:
        return
    params, grads, exp_avgs, exp_avg_sqs, steps = lists
    lr, beta1, beta2, eps = hyper
    torch._foreach_add_(steps, 1)
    torch._fused_adam_(
        params, grads, exp_avgs, exp_avg_sqs, [], steps,
        lr=lr, beta1=beta1, beta2=beta2, weight_decay=0.0, eps=eps, amsgrad=False, maximize=False,
    )  # fmt: skip


def _set_grads(module: torch.nn.Module, grads: list[torch.Tensor]) -> None:
    for param, grad in zip(module.parameters(), grads):
        param.grad = grad


def _bc_phase(actor: Actor, obs: torch.Tensor, demo_action: torch.Tensor) -> tuple[list[torch.Tensor], torch.Tensor]:
    """BC: the L1 between tanh(μ) and a_E, and the actor's gradients of it."""
    p = _actor_forward(actor, obs)
    k, a = p.mean.shape
    mean_action = torch.tanh(p.mean)
    diff = mean_action - demo_action
    loss = diff.abs().mean(dim=-1).mean()
    g_mean = diff.sign_().mul_((1.0 - mean_action.square()) / (k * a))
    return _actor_grads(actor, p, slice(None), g_mean, torch.zeros_like(p.log_std)), loss


def _critic_phase(
    actor: Actor,
    critic: TwinCritic,
    target: TwinCritic,
    batch: tuple[torch.Tensor, ...],
    actor_obs: list[torch.Tensor],
    demo: tuple[torch.Tensor, torch.Tensor] | None,
    noise: torch.Tensor,
    alpha: torch.Tensor,
    gamma: float,
) -> tuple[list[torch.Tensor], torch.Tensor, _ActorPass, torch.Tensor]:
    """The one actor pass (s′ of the critic batch, then ``actor_obs``), the target y with one
    target pass (also giving QCO's Q⁻(s_d, a_d) for ``demo``), the critic loss and its gradients."""
    obs, action, reward, next_obs, done = batch
    n = len(obs)
    p = _actor_forward(actor, torch.cat([next_obs, *actor_obs]))
    _, next_action, next_log_prob = _sample(p, slice(0, n), noise)
    target_obs, target_action = next_obs, next_action
    if demo is not None:
        target_obs = torch.cat([target_obs, demo[0]])
        target_action = torch.cat([target_action, demo[1]])
    q_target = _critic_forward(target, target_obs, target_action).q.min(dim=0).values
    y = reward + gamma * (1.0 - done) * (q_target[:n] - alpha * next_log_prob)
    c = _critic_forward(critic, obs, action)
    error = c.q - y.unsqueeze(0)
    critic_loss = error.square().mean(dim=1).sum()
    return _critic_grads(critic, c, error.mul_(2.0 / n)), critic_loss, p, q_target[n:]


def _actor_phase(
    actor: Actor,
    critic: TwinCritic,
    p: _ActorPass,
    n: int,
    m: int,
    noise: torch.Tensor,
    alpha: torch.Tensor,
    qco: tuple[torch.Tensor, torch.Tensor, torch.Tensor] | None,
    bc: tuple[torch.Tensor, float, float] | None,
    target_entropy: float,
) -> tuple[list[torch.Tensor], torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
    """The actor loss through the updated, frozen critics on rows ``n:`` of ``p`` (B_RL's ``m``,
    then QCO's demonstrations ``qco`` = (s_d, a_d, Q⁻(s_d, a_d)), then BC-SAC's ``bc`` =
    (a_E, clip, λ)); the actor's gradients, ∂J(α)/∂log α, the loss, mean C and its nonzero share."""
    r = m if qco is None else m + len(qco[0])
    pi_rows, bc_rows = slice(n, n + r), slice(n + r, None)
    std, action, log_prob = _sample(p, pi_rows, noise)
    c_pi = _critic_forward(critic, p.obs[pi_rows], action)
    q_pi = c_pi.q.min(dim=0).values
    actor_loss = (alpha * log_prob[:m] - q_pi[:m]).mean()
    g_action = torch.zeros_like(action)
    g_action[:m] = _min_q_action_grad(critic, c_pi, slice(0, m), torch.full_like(q_pi[:m], -1.0 / m), action.shape[1])
    mean_c = nonzero_c = torch.zeros(())
    if qco is not None:
        weight = q_compared_weight(qco[2], q_pi[m:])
        diff = action[m:] - qco[1]
        actor_loss = actor_loss + (weight * diff.abs().mean(dim=-1)).mean()
        g_action[m:] = diff.sign_().mul_(weight.unsqueeze(-1) / diff.numel())
        mean_c, nonzero_c = weight.mean(), (weight > 0).float().mean()
    # Through a = tanh(pre), pre = μ + σε and log π (d log π/d pre = 2·tanh(pre)).
    g_log_prob = torch.zeros_like(log_prob)
    g_log_prob[:m] = alpha / m
    g_log_prob = g_log_prob.unsqueeze(-1)
    g_pre = g_action.mul_(1.0 - action.square()).add_(2.0 * action * g_log_prob)
    g_log_std = g_pre * std * noise - g_log_prob
    g_mean = g_pre
    if bc is not None:
        # −λ·mean log π(a_E|s_E): d log π/dμ = ε/σ and d log π/d log σ = ε² − 1, ε = (atanh a_E − μ)/σ.
        demo_action, clip, bc_lambda = bc
        mean_d, log_std_d = p.mean[bc_rows], p.log_std[bc_rows]
        pre_d = torch.atanh(demo_action.clamp(-clip, clip))
        std_d = log_std_d.exp()
        noise_d = (pre_d - mean_d) / std_d
        demo_log_prob = gaussian_log_prob(noise_d, log_std_d) - tanh_log_det(pre_d)
        actor_loss = actor_loss - bc_lambda * demo_log_prob.mean()
        g = -bc_lambda / len(demo_action)
        g_mean = torch.cat([g_mean, noise_d / std_d * g])
        g_log_std = torch.cat([g_log_std, (noise_d.square() - 1.0) * g])
    grads = _actor_grads(actor, p, slice(n, None), g_mean, g_log_std)
    # Temperature: ∂/∂log α of −mean(log α·(log π + H̄)).
    alpha_grad = -(log_prob[:m] + target_entropy).mean()
    return grads, alpha_grad, actor_loss, mean_c, nonzero_c


class Phases:
    """The critic and actor phases a fused step calls: plain, or (``compile_after`` not None)
    compiled by inductor from the step after ``compile_after`` steps on."""

    @classmethod
    def for_run(cls, settings: TrainSettings, observation_size: int, action_size: int) -> Phases:
        """A run's phases: plain, or for ``update_path="compiled"`` compiled after
        :data:`COMPILE_AFTER` steps (:data:`WARM_COMPILE_AFTER` where these shapes compiled before)."""
        if settings.update_path != "compiled":
            return cls()
        s = settings
        shapes = (s.method, s.uses_qnfd, s.uses_qco, s.hidden, s.batch_size, s.demo_batch_size, s.device)
        key = repr((torch.__version__, observation_size, action_size, *shapes))
        phases = cls(COMPILE_AFTER, key)
        if phases.marker is not None and phases.marker.exists():
            phases.compile_after = WARM_COMPILE_AFTER
        return phases

    def __init__(self, compile_after: int | None = None, key: str | None = None) -> None:
        self.critic: Callable[..., Any] = _critic_phase
        self.actor: Callable[..., Any] = _actor_phase
        self.compile_after = compile_after
        self.steps = 0
        self.compile_s: float | None = None
        """Wall seconds of the first compiled step (tracing, compiling or loading from the cache)."""
        self.cache_hits: int | None = None
        self._counted = (0, 0)
        self.note: str | None = None
        """A line for the progress output once the step is compiled; the trainer takes it."""
        digest = None if key is None else hashlib.sha256(key.encode()).hexdigest()[:16]
        self.marker = None if digest is None else Path(os.environ["TORCHINDUCTOR_CACHE_DIR"]) / "qcsac" / digest
        """Written after a compile: these shapes are in inductor's cache."""

    def step_starts(self) -> bool:
        """Counts a step; True for the one that compiles."""
        self.steps += 1
        if self.compile_after is None or self.steps != self.compile_after + 1:
            return False
        self._counted = self._cache_counts()
        self.critic = torch.compile(_critic_phase, dynamic=False)
        self.actor = torch.compile(_actor_phase, dynamic=False)
        return True

    @staticmethod
    def _cache_counts() -> tuple[int, int]:
        from torch._dynamo.utils import counters

        return int(counters["inductor"]["fxgraph_cache_hit"]), int(counters["inductor"]["fxgraph_cache_miss"])

    def compiled(self, seconds: float) -> None:
        """Notes the compiling step's time and how much inductor found in its cache."""
        hits, misses = (now - before for now, before in zip(self._cache_counts(), self._counted))
        self.compile_s, self.cache_hits = seconds, hits
        source = f"{self.cache_hits} of {self.cache_hits + misses} graphs from the cache"
        where = os.environ["TORCHINDUCTOR_CACHE_DIR"]
        self.note = f"update compiled after {self.compile_after} steps in {seconds:.1f} s ({source}, {where})"
        if self.marker is not None:
            self.marker.parent.mkdir(parents=True, exist_ok=True)
            self.marker.touch()


def update(
    parts: Parts, rl: Batch | None, demo: Batch | None, phases: Phases | None = None
) -> tuple[torch.Tensor, ...]:
    """One gradient step; returns the statistics of :data:`qcsac.learn.learner.STAT_NAMES`."""
    if phases is None or not phases.step_starts():
        return _update(parts, rl, demo, phases or _PLAIN)
    start = time.perf_counter()
    stats = _update(parts, rl, demo, phases)
    phases.compiled(time.perf_counter() - start)
    return stats


@torch.no_grad()
def _update(parts: Parts, rl: Batch | None, demo: Batch | None, phases: Phases) -> tuple[torch.Tensor, ...]:
    """One gradient step; returns the statistics of :data:`qcsac.learn.learner.STAT_NAMES`."""
    s = parts.settings
    actor, critic = parts.actor, parts.critic
    zero = torch.zeros(())
    if not s.uses_critics:
        if demo is None:
            raise ValueError("BC needs a demonstration batch")
        grads, loss = _bc_phase(actor, demo.obs, demo.action)
        _set_grads(actor, grads)
        _step(parts.actor_optim)
        return zero, loss, zero, zero, zero
    if rl is None:
        raise ValueError(f"{s.method} needs a replay batch")
    if s.method == "bcsac" and demo is None:
        raise ValueError("BC-SAC needs a demonstration batch")
    qco_demo = demo if s.uses_qco else None
    bc_demo = demo if s.method == "bcsac" else None
    batch = critic_batch(rl, demo, s.uses_qnfd)
    n, m = len(batch), len(rl)
    actor_obs = [rl.obs] + ([] if qco_demo is None else [qco_demo.obs]) + ([] if bc_demo is None else [bc_demo.obs])
    # The eager step's two draws, in its order: ε for s′ of the critic batch, then for the actor batch.
    shape = (n, actor.action_size)
    dtype, device = rl.obs.dtype, rl.obs.device
    noise_next = torch.randn(shape, generator=parts.generator, device=device, dtype=dtype)
    pi_rows = m + (0 if qco_demo is None else len(qco_demo))
    noise_pi = torch.randn((pi_rows, shape[1]), generator=parts.generator, device=device, dtype=dtype)
    alpha = parts.log_alpha.exp()

    qco_pair = None if qco_demo is None else (qco_demo.obs, qco_demo.action)
    grads, critic_loss, p, q_target_demo = phases.critic(
        actor, critic, parts.critic_target, batch.fields(), actor_obs, qco_pair, noise_next, alpha, s.gamma
    )
    _set_grads(critic, grads)
    _step(parts.critic_optim)

    qco = None if qco_demo is None else (qco_demo.obs, qco_demo.action, q_target_demo)
    bc = None if bc_demo is None else (bc_demo.action, s.bc_action_clip, s.bc_lambda)
    grads, alpha_grad, actor_loss, mean_c, nonzero_c = phases.actor(
        actor, critic, p, n, m, noise_pi, alpha, qco, bc, s.target_entropy
    )
    _set_grads(actor, grads)
    parts.log_alpha.grad = alpha_grad
    _step(parts.actor_optim, parts.alpha_optim)

    torch._foreach_lerp_(list(parts.critic_target.parameters()), list(critic.parameters()), s.tau)
    return critic_loss, actor_loss, alpha, mean_c, nonzero_c


_PLAIN = Phases()
