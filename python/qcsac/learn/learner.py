"""One gradient step of every method, top to bottom (Algorithm 1 lines 17–23).

- Critics (all but BC): J_Q = Σ_i E_B[(Q_θi(s, a) − r − γ(1 − d)(min_j Q⁻_j(s', a') − α log π(a'|s')))²]
  over B = B_RL (∪ B_BC with QNfD).
- Actor: J_SAC = E_B_RL[α log π(ã|s) − min_i Q_θi(s, ã)] plus the method's demonstration
  term: QC-SAC's C-weighted L1 (QCO), BC-SAC's −λ·log π(a_E|s_E); BC alone minimises
  the L1 between its mean action and a_E. The critics are frozen for the actor loss.
- Temperature: J(α) = E_B_RL[−α (log π(ã|s) + H̄)].
- Target critics: θ̄ ← τθ + (1 − τ)θ̄.

With ``update_path="fused"`` (or ``"compiled"``) the same step is computed by
:mod:`qcsac.learn.fused` (hand-derived gradients, no autograd); the code below is the
``eager`` path.

With ``precision="bf16"`` the network passes of the update run on bf16 copies of the
weights (:mod:`qcsac.learn.precision`); everything else, acting included, is fp32.

``grad_norms`` also measures, on the same graph before the actor's backward, the L2 norm
of the actor's gradient from J_SAC alone and from the demonstration term alone;
``demo_term_scale`` multiplies the demonstration term (both eager only).
"""

from __future__ import annotations

import copy
from contextlib import AbstractContextManager, nullcontext
from typing import Any

import numpy as np
import torch

from qcsac.learn import fused
from qcsac.learn.networks import Actor, TwinCritic
from qcsac.learn.precision import MasterWeights, bf16_passes
from qcsac.learn.qco import l1_per_row, q_compared_weight, qco_bc_loss
from qcsac.learn.qnfd import critic_batch
from qcsac.learn.settings import TrainSettings
from qcsac.learn.transitions import Batch
from qcsac.run_folder import ACTOR_GRADIENT_METRICS

STAT_NAMES = ("critic_loss", "actor_loss", "alpha", "mean_c", "nonzero_c")
"""What :meth:`Learner.update` accumulates, in this order; with ``grad_norms``
:data:`~qcsac.run_folder.ACTOR_GRADIENT_METRICS` follow (:attr:`Learner.stat_names`)."""


class Learner:
    """Networks, optimisers and the update of one method."""

    def __init__(
        self, settings: TrainSettings, observation_size: int, action_size: int, obs_scale: np.ndarray | None = None
    ) -> None:
        self.settings = settings
        device = torch.device(settings.device)
        self.device = device
        torch.manual_seed(settings.seed)
        bounds = settings.log_std_bound, settings.squash_correction
        self.actor = Actor(observation_size, action_size, settings.hidden, obs_scale, *bounds).to(device)
        self.actor_optim = torch.optim.Adam(self.actor.parameters(), lr=settings.lr, fused=True)
        self.critic = TwinCritic(observation_size, action_size, settings.hidden, obs_scale).to(device)
        self.critic_target = copy.deepcopy(self.critic).requires_grad_(False)
        self.critic_optim = torch.optim.Adam(self.critic.parameters(), lr=settings.lr, fused=True)
        self.log_alpha = torch.tensor(float(np.log(settings.initial_alpha)), device=device, requires_grad=True)
        self.alpha_optim = torch.optim.Adam([self.log_alpha], lr=settings.lr, fused=True)
        self.networks: tuple[MasterWeights, ...] = (self.actor, self.critic, self.critic_target)
        if settings.precision == "bf16":
            for network in self.networks:
                network.keep_bf16_copies()
        self.generator = torch.Generator(device=device)
        self.generator.manual_seed(settings.seed)
        self.stat_names = (*STAT_NAMES, *ACTOR_GRADIENT_METRICS) if settings.grad_norms else STAT_NAMES
        self.stats = torch.zeros(len(self.stat_names), dtype=torch.float64)
        self.updates_since_read = 0
        self.phases = fused.Phases.for_run(settings, observation_size, action_size)

    @torch.no_grad()
    def act(self, obs: np.ndarray, deterministic: bool) -> np.ndarray:
        """Actions for a batch of observations: sampled from π, or its mean."""
        x = torch.as_tensor(obs, device=self.device)
        if deterministic:
            action = self.actor.mean_action(x)
        else:
            action, _ = self.actor.sample(x, self.generator)
        return action.cpu().numpy()

    def update(self, rl: Batch | None, demo: Batch | None) -> None:
        """One gradient step on B_RL (``rl``) and B_BC (``demo``)."""
        s = self.settings
        if s.update_path != "eager":
            self._accumulate(*fused.update(self, rl, demo, self.phases))
            return
        if not s.uses_critics:
            if demo is None:
                raise ValueError("BC needs a demonstration batch")
            with self._passes():
                loss = l1_per_row(self.actor.mean_action(demo.obs), demo.action).mean()
            self._step(self.actor_optim, loss, self.actor)
            self._accumulate(torch.zeros(()), loss.detach(), torch.zeros(()), torch.zeros(()), torch.zeros(()))
            return
        if rl is None:
            raise ValueError(f"{s.method} needs a replay batch")
        alpha = self.log_alpha.exp().detach()
        qco_demo = demo if s.uses_qco else None

        # Critics on B = B_RL (∪ B_BC); one target pass also gives QCO's Q⁻(s_d, a_d).
        batch = critic_batch(rl, demo, s.uses_qnfd)
        n = len(batch)
        with torch.no_grad(), self._passes():
            next_action, next_log_prob = self.actor.sample(batch.next_obs, self.generator)
            target_obs, target_action = batch.next_obs, next_action
            if qco_demo is not None:
                target_obs = torch.cat([target_obs, qco_demo.obs])
                target_action = torch.cat([target_action, qco_demo.action])
            q_target = self.critic_target.min_q(target_obs, target_action)
            soft_next = q_target[:n] - alpha * next_log_prob
            y = batch.reward + s.gamma * (1.0 - batch.done) * soft_next
            q_target_demo = q_target[n:]
        with self._passes():
            q = self.critic(batch.obs, batch.action)
        critic_loss = (q - y.unsqueeze(0)).pow(2).mean(dim=1).sum()
        self._step(self.critic_optim, critic_loss, self.critic)

        # Actor on B_RL (and B_BC for the demonstration term), critics frozen.
        m = len(rl)
        actor_obs = rl.obs if qco_demo is None else torch.cat([rl.obs, qco_demo.obs])
        self.critic.requires_grad_(False)
        with self._passes():
            action, log_prob = self.actor.sample(actor_obs, self.generator)
            q_pi = self.critic.min_q(actor_obs, action)
        self.critic.requires_grad_(True)
        actor_loss = sac_term = (alpha * log_prob[:m] - q_pi[:m]).mean()
        mean_c = torch.zeros(())
        nonzero_c = torch.zeros(())
        demo_term: torch.Tensor | None = None
        if qco_demo is not None:
            weight = q_compared_weight(q_target_demo, q_pi[m:])
            demo_term = self._scaled(qco_bc_loss(weight, action[m:], qco_demo.action))
            actor_loss = actor_loss + demo_term
            mean_c = weight.mean()
            nonzero_c = (weight > 0).float().mean()
        elif s.method == "bcsac":
            if demo is None:
                raise ValueError("BC-SAC needs a demonstration batch")
            with self._passes():
                demo_log_prob = self.actor.log_prob(demo.obs, demo.action, s.bc_action_clip)
            demo_term = self._scaled(s.bc_lambda * demo_log_prob.mean())
            actor_loss = actor_loss - demo_term
        grad_norms = self._actor_grad_norms(sac_term, demo_term) if s.grad_norms and demo_term is not None else ()
        self._step(self.actor_optim, actor_loss, self.actor)

        alpha_loss = -(self.log_alpha * (log_prob[:m].detach() + s.target_entropy)).mean()
        self._step(self.alpha_optim, alpha_loss)

        with torch.no_grad():
            torch._foreach_lerp_(list(self.critic_target.parameters()), list(self.critic.parameters()), s.tau)
        self.critic_target.refresh_bf16_copies()
        self._accumulate(critic_loss.detach(), actor_loss.detach(), alpha, mean_c.detach(), nonzero_c, *grad_norms)

    def _scaled(self, demo_term: torch.Tensor) -> torch.Tensor:
        """The demonstration term times ``demo_term_scale``; at 1 not multiplied at all, so
        the default update's arithmetic is what it was before the setting."""
        scale = self.settings.demo_term_scale
        return demo_term if scale == 1.0 else demo_term * scale

    def _actor_grad_norms(self, *terms: torch.Tensor) -> tuple[torch.Tensor, ...]:
        """Each term's own actor gradient, L2 norm over all the actor's weights together (fp32).

        ``autograd.grad`` on the update's graph, kept for the backward that follows: it
        writes no ``.grad``, so the step is bit for bit the one without it. The gradients
        are taken where the passes take them (the bf16 copies under bf16), as the step's."""
        weights = self.actor.gradient_weights()
        norms = []
        for term in terms:
            grads = torch.autograd.grad(term, weights, retain_graph=True, allow_unused=True)
            flat = [g.float().reshape(-1) for g in grads if g is not None]
            norms.append(torch.linalg.vector_norm(torch.cat(flat)) if flat else torch.zeros(()))
        return tuple(norms)

    def _passes(self) -> AbstractContextManager[None]:
        """The arithmetic of the update's network passes: on the bf16 copies, or as they are."""
        return bf16_passes(*self.networks) if self.settings.precision == "bf16" else nullcontext()

    @staticmethod
    def _step(optimizer: torch.optim.Optimizer, loss: torch.Tensor, network: MasterWeights | None = None) -> None:
        """One fp32 optimiser step on ``loss``; ``network``'s bf16 copies, if any, take
        their gradients there and the new weights back."""
        optimizer.zero_grad(set_to_none=True)
        loss.backward()  # type: ignore[no-untyped-call]
        if network is not None:
            network.move_grads_to_master()
        optimizer.step()
        if network is not None:
            network.refresh_bf16_copies()

    def _accumulate(self, *values: torch.Tensor) -> None:
        self.stats += torch.stack([v.to(torch.float64).reshape(()) for v in values])
        self.updates_since_read += 1

    def read_stats(self) -> dict[str, float]:
        """Means of the update statistics since the last read (NaN when there were none)."""
        n = self.updates_since_read
        values = (self.stats / n).tolist() if n else [float("nan")] * len(self.stat_names)
        self.stats.zero_()
        self.updates_since_read = 0
        return dict(zip(self.stat_names, values))

    @property
    def alpha(self) -> float:
        """The current temperature α."""
        return float(self.log_alpha.detach().exp())

    def state_dict(self) -> dict[str, Any]:
        """Networks, optimisers, temperature, the sampling generator and the statistics
        accumulated since the last read (a checkpoint may fall in mid-episode)."""
        return {
            "actor": self.actor.state_dict(),
            "critic": self.critic.state_dict(),
            "critic_target": self.critic_target.state_dict(),
            "log_alpha": self.log_alpha.detach().clone(),
            "actor_optim": self.actor_optim.state_dict(),
            "critic_optim": self.critic_optim.state_dict(),
            "alpha_optim": self.alpha_optim.state_dict(),
            "generator": self.generator.get_state(),
            "stats": self.stats.clone(),
            "updates_since_read": self.updates_since_read,
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Inverse of :meth:`state_dict`."""
        self.actor.load_state_dict(state["actor"])
        self.critic.load_state_dict(state["critic"])
        self.critic_target.load_state_dict(state["critic_target"])
        with torch.no_grad():
            self.log_alpha.copy_(state["log_alpha"])
        self.actor_optim.load_state_dict(state["actor_optim"])
        self.critic_optim.load_state_dict(state["critic_optim"])
        self.alpha_optim.load_state_dict(state["alpha_optim"])
        self.generator.set_state(state["generator"])
        self.stats.copy_(state["stats"])
        self.updates_since_read = int(state["updates_since_read"])
        for network in self.networks:
            network.refresh_bf16_copies()
