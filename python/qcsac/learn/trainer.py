"""The training loop of Algorithm 1 for every method, with checkpoints that resume exactly.

Each iteration: act in every env (a ~ π, or π's mean for BC), store the transitions in
D_RL and in each env's D_epi; at an episode's end apply SDDU and log it; then one
gradient step per env step. Checkpoints hold everything that changes (networks,
optimisers, buffers, demonstration set, generator, the simulator's state), so
``--resume`` continues as if never stopped.
"""

from __future__ import annotations

import json
import math
import time
from collections import deque
from pathlib import Path
from typing import Any

import numpy as np
import torch

from qcsac.learn import checkpoint
from qcsac.learn.episodes import EpisodeRecord
from qcsac.learn.evaluation import HELD_OUT_SEED_BASE, run_episodes, summarize
from qcsac.learn.learner import Learner
from qcsac.learn.run_log import RunLog, versions, write_json_atomic
from qcsac.learn.sddu import initial_mean_return, offer_episode
from qcsac.learn.settings import TrainSettings
from qcsac.learn.transitions import DemoSet, ReplayBuffer
from qcsac.sim import BatchSim, Outcome

CHECKPOINT = "checkpoint.pt"
POLICY = "policy.pt"
FORMAT = 1


class TrainingDivergedError(RuntimeError):
    """A loss became NaN or infinite; the last good checkpoint is kept."""


def load_demo_set(settings: TrainSettings, observation_size: int, action_size: int) -> DemoSet:
    """D from the configured (or built-in) demonstrations, with r̄_epi."""
    from qcsac import demos

    path = Path(settings.demos) if settings.demos else demos.builtin_path()
    data = demos.load(path)
    if data.observations.shape[1] != observation_size:
        raise ValueError(
            f"{path}: observations have {data.observations.shape[1]} entries, the env has {observation_size}"
        )
    demo_set = DemoSet(observation_size, action_size, settings.device, capacity=max(4096, 2 * data.num_steps))
    for start, length in zip(data.episode_starts, data.episode_lengths):
        rows = slice(int(start), int(start + length))
        demo_set.append_episode(
            data.observations[rows],
            data.actions[rows],
            data.rewards[rows],
            data.next_observations[rows],
            data.terminated[rows].astype(np.float32),
        )
    demo_set.mean_return = initial_mean_return(np.asarray(data.episode_returns))
    return demo_set


class Trainer:
    """One run in one directory."""

    def __init__(self, settings: TrainSettings, out: Path, resume: bool = False) -> None:
        self.out = out
        out.mkdir(parents=True, exist_ok=True)
        state = checkpoint.load(out / CHECKPOINT) if resume else None
        if state is not None:
            saved = TrainSettings.from_dict(state["settings"])
            saved.episodes = settings.episodes  # a resumed run may be extended
            settings = saved
        self.settings = settings
        torch.manual_seed(settings.seed)
        self.sim = BatchSim(settings.num_envs, seed=settings.seed, config=settings.config or None)
        n_obs, n_act = self.sim.observation_size, self.sim.action_size
        self.learner = Learner(settings, n_obs, n_act)
        self.replay = ReplayBuffer(settings.buffer_size, n_obs, n_act, settings.device)
        self.demo_set = load_demo_set(settings, n_obs, n_act) if settings.uses_demos else None
        self.obs = self.sim.reset(seed=settings.seed)
        self.records = [EpisodeRecord() for _ in range(settings.num_envs)]
        self.episodes_done = 0
        self.env_steps = 0
        self.updates = 0
        self.wall = 0.0
        if state is not None:
            self._load(state)
        else:
            write_json_atomic(out / "config.json", {"settings": settings.to_dict(), "versions": versions()})
        self.log = RunLog(out, keep_rows=self.episodes_done if state is not None else None)

    def run(self, progress: bool = True) -> dict[str, Any]:
        """Trains until ``settings.episodes`` episodes are done; returns the final summary."""
        s = self.settings
        bar = None
        if progress:
            from tqdm import tqdm

            bar = tqdm(total=s.episodes, initial=self.episodes_done, unit="ep", dynamic_ncols=True)
        recent: deque[tuple[float, bool]] = deque(maxlen=100)
        start = time.perf_counter() - self.wall
        try:
            while self.episodes_done < s.episodes:
                before = self.episodes_done
                finished = self._iteration(start)
                for row in finished:
                    recent.append((float(row["return"]), row["outcome"] == "success"))
                if bar is not None and finished:
                    bar.update(self.episodes_done - before)
                    bar.set_postfix(
                        steps=self.env_steps,
                        success=f"{np.mean([r[1] for r in recent]):.2f}",
                        ret=f"{np.mean([r[0] for r in recent]):.1f}",
                    )
                if _crossed(before, self.episodes_done, s.eval_every):
                    summary = self.evaluate_held_out()
                    self.log.evaluation(self.episodes_done, summary)
                    _append_jsonl(self.out / "eval.jsonl", {"episode": self.episodes_done, **summary})
                if _crossed(before, self.episodes_done, s.checkpoint_every) or self.episodes_done >= s.episodes:
                    self.wall = time.perf_counter() - start
                    self.save()
        finally:
            if bar is not None:
                bar.close()
            self.log.close()
        return {
            "episodes": self.episodes_done,
            "env_steps": self.env_steps,
            "updates": self.updates,
            "wall_s": self.wall,
        }

    def _iteration(self, start: float) -> list[dict[str, Any]]:
        s = self.settings
        action = self.learner.act(self.obs, deterministic=not s.uses_critics)
        next_obs, reward, terminated, truncated, info = self.sim.step(action)
        final = info["final_obs"]
        self.replay.add(self.obs, action, reward, final, terminated.astype(np.float32))
        self.env_steps += s.num_envs
        ended = []
        for i in range(s.num_envs):
            self.records[i].add(self.obs[i], action[i], float(reward[i]), final[i], float(terminated[i]))
            if terminated[i] or truncated[i]:
                ended.append((i, Outcome(int(info["outcome"][i]))))
        self.obs = next_obs
        if self.replay.size >= s.learning_starts:
            for _ in range(s.num_envs):
                self._gradient_step()
        if not ended:
            return []
        window = self.learner.updates_since_read
        stats = self.learner.read_stats()
        if window and not all(math.isfinite(v) for v in stats.values()):
            raise TrainingDivergedError(
                f"a loss became non-finite before episode {self.episodes_done + 1} ({stats}); "
                f"the last good checkpoint is kept in {self.out / CHECKPOINT}"
            )
        rows = []
        for i, outcome in ended:
            record = self.records[i]
            appended = False
            if s.uses_sddu and self.demo_set is not None:
                appended = offer_episode(self.demo_set, *record.arrays())
            self.episodes_done += 1
            row = {
                "episode": self.episodes_done,
                "env_steps": self.env_steps,
                "updates": self.updates,
                "return": record.episode_return,
                "length": len(record),
                "outcome": outcome.label,
                "demo_episodes": self.demo_set.episodes if self.demo_set else 0,
                "demo_transitions": self.demo_set.size if self.demo_set else 0,
                "demo_mean_return": self.demo_set.mean_return if self.demo_set else float("nan"),
                "sddu_appended": int(appended),
                "alpha": self.learner.alpha if s.uses_critics else float("nan"),
                **{k: stats[k] for k in ("critic_loss", "actor_loss", "mean_c", "nonzero_c")},
                "wall_s": round(time.perf_counter() - start, 3),
            }
            self.log.episode(row)
            rows.append(row)
            self.records[i] = EpisodeRecord()
        return rows

    def _gradient_step(self) -> None:
        s = self.settings
        g = self.learner.generator
        rl = self.replay.sample(s.batch_size, g, s.fer_scale if s.fer else None) if s.uses_critics else None
        demo = self.demo_set.sample(s.demo_batch_size, g) if s.samples_demos and self.demo_set is not None else None
        self.learner.update(rl, demo)
        self.updates += 1

    def evaluate_held_out(self) -> dict[str, Any]:
        """Deterministic actions on the fixed held-out scenarios."""
        policy = lambda obs: self.learner.act(obs, deterministic=True)  # noqa: E731
        s = self.settings
        return summarize(run_episodes(policy, s.eval_episodes, HELD_OUT_SEED_BASE + s.seed, s.config or None))

    def save(self) -> None:
        """Checkpoint (atomic) and the deployable policy."""
        self.log.flush()
        state = {
            "format": FORMAT,
            "settings": self.settings.to_dict(),
            "learner": self.learner.state_dict(),
            "replay": self.replay.state_dict(),
            "demo_set": self.demo_set.state_dict() if self.demo_set is not None else None,
            "sim": self.sim.save_state(),
            "obs": self.obs.copy(),
            "records": [r.__dict__ for r in self.records],
            "counters": {
                "episodes": self.episodes_done,
                "env_steps": self.env_steps,
                "updates": self.updates,
                "wall": self.wall,
            },
            "torch_rng": torch.get_rng_state(),
        }
        checkpoint.save_atomic(self.out / CHECKPOINT, state)
        checkpoint.save_atomic(
            self.out / POLICY,
            {
                "format": FORMAT,
                "actor": self.learner.actor.state_dict(),
                "hidden": self.settings.hidden,
                "observation_size": self.sim.observation_size,
                "action_size": self.sim.action_size,
                "settings": self.settings.to_dict(),
                "episodes": self.episodes_done,
            },
        )

    def _load(self, state: dict[str, Any]) -> None:
        if state["format"] != FORMAT:
            raise ValueError(f"checkpoint format {state['format']}, this version reads {FORMAT}")
        self.learner.load_state_dict(state["learner"])
        self.replay.load_state_dict(state["replay"])
        if self.demo_set is not None and state["demo_set"] is not None:
            self.demo_set.load_state_dict(state["demo_set"])
        self.sim.load_state(state["sim"])
        self.obs = state["obs"]
        self.records = [EpisodeRecord(**r) for r in state["records"]]
        c = state["counters"]
        self.episodes_done, self.env_steps, self.updates, self.wall = (
            c["episodes"],
            c["env_steps"],
            c["updates"],
            c["wall"],
        )
        torch.set_rng_state(state["torch_rng"])
        evals = self.out / "eval.jsonl"
        if evals.exists():
            kept = [
                line for line in evals.read_text().splitlines() if json.loads(line)["episode"] <= self.episodes_done
            ]
            evals.write_text("".join(line + "\n" for line in kept))


def _crossed(before: int, after: int, every: int) -> bool:
    return every > 0 and after // every > before // every


def _append_jsonl(path: Path, row: dict[str, Any]) -> None:
    with path.open("a") as f:
        f.write(json.dumps(row) + "\n")
