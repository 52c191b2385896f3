"""The training loop of Algorithm 1 for every method, with checkpoints that resume exactly.

Each iteration: act in every env (a ~ π, or π's mean for BC), store the transitions in
D_RL and in each env's D_epi; at an episode's end apply SDDU and log it; then one
gradient step per env step. Checkpoints hold everything that changes (networks,
optimisers, buffers, demonstration set, generator, the simulator's state), so
``--resume`` continues as if never stopped.

The run folder never loses or mixes data: everything is validated before the folder is
made, an existing run is replaced only when asked (``force``), a resumed run must agree
with the saved one except in :data:`RESUMABLE` settings, Ctrl-C and SIGTERM stop at the
next step with a checkpoint, and a kill at any moment leaves a loadable checkpoint.
"""

from __future__ import annotations

import dataclasses
import math
import shutil
import signal
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np
import torch

from qcsac._io import warn
from qcsac.learn import checkpoint
from qcsac.learn.episodes import EpisodeRecord
from qcsac.learn.hardware import check_device
from qcsac.learn.learner import Learner
from qcsac.learn.progress import Progress, crossed
from qcsac.learn.provenance import demo_source, resume_provenance, run_provenance
from qcsac.learn.run_lock import RunLock
from qcsac.learn.run_log import RunLog
from qcsac.learn.sddu import initial_mean_return, offer_episode
from qcsac.learn.settings import TrainSettings, resume_settings
from qcsac.learn.transitions import Batch, DemoSet, ReplayBuffer
from qcsac.run_folder import (
    ACTOR_GRADIENT_METRICS,
    CHECKPOINT,
    EVALS,
    POLICY,
    SUMMARY,
    RunFolderError,
    append_jsonl,
    metrics_columns,
    prepare_folder,
    record_resume,
    trim_evals,
    write_config,
    write_summary,
)
from qcsac.scoring import held_out_sim_seed, play_episodes, summarize
from qcsac.sim import BatchSim, Outcome, episode_steps

FORMAT = 2


class TrainingDivergedError(RuntimeError):
    """A loss became NaN or infinite; the last good checkpoint is kept."""


class TrainingInterruptedError(Exception):
    """Ctrl-C or SIGTERM stopped the run after writing a checkpoint."""

    def __init__(self, message: str, signum: int) -> None:
        super().__init__(message)
        self.signum = signum
        """The signal that stopped it (a shell reports 128 + this as the exit status)."""


def load_demo_set(settings: TrainSettings, observation_size: int, action_size: int) -> tuple[DemoSet, dict[str, str]]:
    """D from the configured (or built-in) demonstrations, with r̄_epi, and where it came
    from (:func:`qcsac.learn.provenance.demo_source`: its path and digest)."""
    from qcsac import demos

    path = Path(settings.demos) if settings.demos else demos.builtin_path(settings.benchmark)
    data = demos.load(path)
    if data.benchmark != settings.benchmark:
        raise ValueError(
            f"{path}: demonstrations of benchmark {data.benchmark}; this run trains on {settings.benchmark} "
            f"(record them on it: python -m qcsac.demos --benchmark {settings.benchmark})"
        )
    if data.observations.shape[1] != observation_size:
        raise ValueError(
            f"{path}: observations have {data.observations.shape[1]} entries, the env has {observation_size}"
        )
    demo_set = DemoSet(observation_size, action_size, settings.device, appended_capacity=settings.demo_capacity)
    rows = Batch(
        *(
            torch.from_numpy(np.asarray(a, dtype=np.float32))
            for a in (data.observations, data.actions, data.rewards, data.next_observations, data.terminated)
        )
    )
    demo_set.load_originals(rows, len(data.episode_lengths))
    demo_set.mean_return = initial_mean_return(np.asarray(data.episode_returns))
    return demo_set, demo_source(path, data)


def _make_folder(out: Path) -> Path | None:
    """Makes ``out`` (with its parents); returns the topmost folder made, None if it existed."""
    made = next((p for p in reversed((out, *out.parents)) if not p.exists()), None)
    out.mkdir(parents=True, exist_ok=True)
    return made


class Trainer:
    """One run in one directory."""

    def __init__(
        self,
        settings: TrainSettings,
        out: Path,
        resume: dict[str, Any] | None = None,
        force: bool = False,
        threads: int | None = None,
        precision_check: dict[str, Any] | None = None,
        update_path_check: dict[str, Any] | None = None,
    ) -> None:
        """A new run in ``out`` or, with ``resume`` (a loaded checkpoint), the saved one
        continued. Nothing is written before the settings, device, simulator config
        and demonstrations have been checked. ``threads`` (torch's), ``precision_check``
        (train's measured bf16 check) and ``update_path_check`` (``--update-path auto``'s
        timing) are recorded with the CPU in ``config.json``."""
        self.out = out
        self.precision_check = precision_check
        self.update_path_check = update_path_check
        self.threads = torch.get_num_threads() if threads is None else threads
        if resume is not None:
            if resume["format"] != FORMAT:
                raise ValueError(f"checkpoint format {resume['format']}, this version reads {FORMAT}")
            settings = resume_settings(resume, dataclasses.asdict(settings))
            done = int(resume["counters"]["episodes"])
            if settings.episodes < done:
                raise RunFolderError(
                    f"--episodes {settings.episodes}: {out} has already trained {done} episodes; "
                    f"give --episodes {done} or more to continue it"
                )
        self.settings = settings
        check_device(settings.device)
        torch.manual_seed(settings.seed)
        self.sim = BatchSim(
            settings.num_envs,
            seed=settings.seed,
            config=settings.config or None,
            threads=1,
            benchmark=settings.benchmark,
        )
        n_obs, n_act = self.sim.observation_size, self.sim.action_size
        self.learner = Learner(settings, n_obs, n_act)
        self.replay = ReplayBuffer(settings.buffer_size, n_obs, n_act, settings.device)
        self.demo_set: DemoSet | None = None
        demos_from = None
        if settings.uses_demos and resume is None:
            self.demo_set, demos_from = load_demo_set(settings, n_obs, n_act)
        elif settings.uses_demos:
            self.demo_set = DemoSet(n_obs, n_act, settings.device, appended_capacity=settings.demo_capacity)
        self.obs = self.sim.reset(seed=settings.seed)
        self.records = [EpisodeRecord() for _ in range(settings.num_envs)]
        self.episodes_done = 0
        self.env_steps = 0
        self.updates = 0
        self.wall = 0.0
        self.stop_signal: str | None = None
        self.last_eval: tuple[int, float] | None = None
        provenance = (
            resume_provenance(self.threads)
            if resume is not None
            else run_provenance(
                settings, self.threads, precision_check, self.sim.config(), demos_from, update_path_check
            )
        )
        self._lock = RunLock(out)
        made = _make_folder(out)
        try:
            self._lock.acquire()
            if resume is not None:
                self._load(resume)
                checkpoint.remove_temporaries(out)
                record_resume(out, settings.to_dict(), self.episodes_done, provenance)
            else:
                prepare_folder(out, force)
                write_config(out, provenance)
            self.log = RunLog(
                out,
                keep_rows=self.episodes_done if resume is not None else None,
                keep_steps=self.env_steps if resume is not None else None,
                columns=metrics_columns(settings.grad_norms),
            )
        except BaseException:
            self._lock.release()
            if made is not None:  # nothing of a run that never started is left behind
                shutil.rmtree(made, ignore_errors=True)
            raise

    def close(self) -> None:
        """Closes the logs and gives up the run folder's lock (``run`` does this when it returns)."""
        if hasattr(self, "log"):
            self.log.close()
        self._lock.release()

    def run(self, progress: bool = True) -> dict[str, Any]:
        """Trains until ``settings.episodes`` episodes are done; returns the final summary.

        ``progress``: a bar on a terminal, else a status line every ``status_every``
        episodes on stderr. Raises :class:`TrainingInterruptedError` after Ctrl-C or SIGTERM
        (with a checkpoint written)."""
        s = self.settings
        shown = Progress(
            s.episodes, self.episodes_done, self.updates > 0, s.status_every, progress, episode_steps(self.sim.config())
        )
        start = time.perf_counter() - self.wall
        try:
            with self._stop_requests():
                while self.episodes_done < s.episodes:
                    if self.stop_signal is not None:
                        self.wall = time.perf_counter() - start
                        self.save()
                        raise TrainingInterruptedError(
                            f"{self.stop_signal}: stopped at episode {self.episodes_done} (env step "
                            f"{self.env_steps}) with a checkpoint; continue with --resume {self.out}",
                            signal.Signals[self.stop_signal],
                        )
                    before = self.episodes_done
                    finished = self._iteration(start)
                    fps = shown.episodes_ended(
                        finished, before, self.episodes_done, self.env_steps, self.updates, self.last_eval
                    )
                    if fps is not None:
                        self.log.rate(self.env_steps, fps)
                    if self.learner.phases.note is not None:
                        shown.note(self.learner.phases.note)
                        self.learner.phases.note = None
                    if crossed(before, self.episodes_done, s.eval_every):
                        summary = self.evaluate_held_out()
                        self.log.evaluation(self.env_steps, summary)
                        append_jsonl(self.out / EVALS, {"episode": self.episodes_done, **summary})
                        self.last_eval = (self.episodes_done, float(summary["success_rate"]))
                        shown.evaluation(self.episodes_done, summary)
                    if crossed(before, self.episodes_done, s.checkpoint_every) or self.episodes_done >= s.episodes:
                        self.wall = time.perf_counter() - start
                        self.save()
        finally:
            shown.close()
            self.close()
        if self.updates == 0:
            warn(
                f"{self.out}: no gradient step was taken (learning starts after {s.learning_starts} env steps; "
                f"the run took {self.env_steps}): {POLICY} holds the untrained actor, marked updates=0"
            )
        summary = {
            "episodes": self.episodes_done,
            "env_steps": self.env_steps,
            "updates": self.updates,
            "wall_s": self.wall,
        }
        write_summary(self.out / SUMMARY, summary)  # after the last checkpoint: run_folder.finished
        return summary

    @contextmanager
    def _stop_requests(self) -> Iterator[None]:
        """Ctrl-C and SIGTERM ask the loop to stop at the next step; a second one stops at once."""
        if threading.current_thread() is not threading.main_thread():
            yield
            return

        def request(signum: int, frame: object) -> None:
            if self.stop_signal is not None:
                raise KeyboardInterrupt
            self.stop_signal = signal.Signals(signum).name

        previous = {sig: signal.signal(sig, request) for sig in (signal.SIGINT, signal.SIGTERM)}
        try:
            yield
        finally:
            for sig, handler in previous.items():
                signal.signal(sig, handler)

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
                **{k: stats[k] for k in ACTOR_GRADIENT_METRICS if s.grad_norms},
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
        # One simulator thread: a second would wait on the core another run holds.
        seed = held_out_sim_seed(s.seed)
        played = play_episodes(policy, s.eval_episodes, seed, s.config or None, threads=1, benchmark=s.benchmark)
        return summarize(*played, benchmark=s.benchmark)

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
            "last_eval": self.last_eval,
        }
        checkpoint.save_atomic(self.out / CHECKPOINT, state, keep_previous=True)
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
                "updates": self.updates,
            },
        )

    def _load(self, state: dict[str, Any]) -> None:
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
        self.last_eval = state["last_eval"]
        trim_evals(self.out, self.episodes_done)
