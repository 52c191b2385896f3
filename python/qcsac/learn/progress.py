"""What a training run shows while it runs: on a terminal a tqdm bar (restarted once learning
starts, because the episodes before it are fast), elsewhere a status line every
``status_every`` episodes on stderr; each held-out evaluation as a line; the rate over the
last 30 s, not since the start.

The time left is estimated in env steps, not episodes: episodes lengthen as the policy
learns to survive, so a per-episode estimate made early runs short. It is the episodes left
at the recent episode length over the recent rate, with the bound at the time limit's length
beside it ("eta 12 min, at most 40")."""

from __future__ import annotations

import sys
import time
from collections import deque
from typing import Any

import numpy as np

from qcsac.sim import Outcome


class Rate:
    """Env steps per second over the last :data:`WINDOW_S` seconds (at least two episode ends),
    not since the start: the rate changes once learning starts and as episodes grow."""

    WINDOW_S = 30.0

    def __init__(self) -> None:
        self.marks: deque[tuple[float, int]] = deque()
        self.fps = 0.0
        self.window_s = 0.0

    def add(self, now: float, env_steps: int) -> float:
        """Notes an episode end at ``now`` with ``env_steps`` done; returns the windowed rate."""
        self.marks.append((now, env_steps))
        while len(self.marks) > 2 and now - self.marks[1][0] >= self.WINDOW_S:
            self.marks.popleft()
        (t0, s0), (t1, s1) = self.marks[0], self.marks[-1]
        self.window_s = t1 - t0
        self.fps = (s1 - s0) / self.window_s if self.window_s > 0 else 0.0
        return self.fps


class Progress:
    """The bar or the status lines of one run (nothing at all with ``show=False``)."""

    def __init__(
        self, total: int, done: int, learning: bool, status_every: int, show: bool, episode_steps: int | None = None
    ) -> None:
        """``episode_steps``: the most steps an episode can take (the bound of the time left)."""
        self.total, self.status_every, self.show, self.learning = total, status_every, show, learning
        self.done, self.episode_steps = done, episode_steps
        self.bar = self._bar(done) if show and sys.stderr.isatty() else None
        self.recent: deque[tuple[float, bool, int]] = deque(maxlen=100)
        self.rate = Rate()

    def _bar(self, done: int) -> Any:
        from tqdm import tqdm

        # tqdm's own remaining time counts episodes; ours (in the postfix) counts env steps.
        form = "{l_bar}{bar}| {n_fmt}/{total_fmt} [{elapsed}, {rate_fmt}{postfix}]"
        return tqdm(total=self.total, initial=done, unit="ep", dynamic_ncols=True, smoothing=0.05, bar_format=form)

    def episodes_ended(
        self,
        rows: list[dict[str, Any]],
        before: int,
        done: int,
        env_steps: int,
        updates: int,
        last_eval: tuple[int, float] | None,
    ) -> float | None:
        """Notes one iteration's ended episodes (``rows``, taking the count from ``before`` to
        ``done``); returns the windowed rate where any ended."""
        for row in rows:
            self.recent.append((float(row["return"]), row["outcome"] == Outcome.SUCCESS.label, int(row["length"])))
        self.done = done
        fps = self.rate.add(time.perf_counter(), env_steps) if rows else None
        if self.bar is not None and not self.learning and updates > 0:
            self.learning = True
            self.bar.close()
            self.bar = self._bar(before)
        if self.bar is not None and rows:
            self.bar.update(done - before)
            self.bar.set_postfix_str(self._postfix(env_steps), refresh=False)
        elif self.show and self.bar is None and crossed(before, done, self.status_every):
            print(self._status_line(done, env_steps, last_eval), file=sys.stderr, flush=True)
        return fps

    def evaluation(self, done: int, summary: dict[str, Any]) -> None:
        """A held-out evaluation's line."""
        if not self.show:
            return
        line = f"episode {done}: held-out success {summary['success_rate']:.3f} ({summary['episodes']} scenarios)"
        self.bar.write(line, file=sys.stderr) if self.bar is not None else print(line, file=sys.stderr)

    def note(self, line: str) -> None:
        """A one-off line (the update path's compile time)."""
        if self.show:
            self.bar.write(line, file=sys.stderr) if self.bar is not None else print(line, file=sys.stderr)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()

    def _means(self) -> dict[str, str]:
        if not self.recent:
            return {"ret": "-", "success": "-"}
        returns, successes, _ = zip(*self.recent)
        return {"ret": f"{np.mean(returns):.1f}", "success": f"{np.mean(successes):.2f}"}

    def eta(self) -> str:
        """The time left, at the recent episode length and, beside it, at the time limit's."""
        if self.rate.window_s <= 0 or self.rate.fps <= 0 or not self.recent:
            return "eta -"
        left = max(self.total - self.done, 0)
        length = float(np.mean([n for _, _, n in self.recent]))
        line = f"eta {_minutes(left * length / self.rate.fps)}"
        if self.episode_steps is not None and self.episode_steps > length:
            line += f", at most {_minutes(left * self.episode_steps / self.rate.fps)}"
        return line

    def _speed(self) -> str:
        if self.rate.window_s <= 0:
            return "rate - (one episode so far)"
        return f"{self.rate.fps:.0f} steps/s (last {self.rate.window_s:.0f} s)"

    def _postfix(self, env_steps: int) -> str:
        means = self._means()
        fps = f"{self.rate.fps:.0f}/s" if self.rate.window_s > 0 else "-/s"
        return f"steps {env_steps} | {fps} | {self.eta()} | ret {means['ret']} | succ {means['success']}"

    def _status_line(self, done: int, env_steps: int, last_eval: tuple[int, float] | None) -> str:
        means = self._means()
        line = (
            f"episode {done}/{self.total} | env steps {env_steps} | {self._speed()} | {self.eta()} | "
            f"return {means['ret']} | success {means['success']} (last {len(self.recent)})"
        )
        if last_eval is not None:
            line += f" | held-out success {last_eval[1]:.3f} (episode {last_eval[0]})"
        return line


def _minutes(seconds: float) -> str:
    if seconds < 90:
        return f"{seconds:.0f} s"
    if seconds < 5400:
        return f"{seconds / 60:.0f} min"
    return f"{seconds / 3600:.1f} h"


def crossed(before: int, after: int, every: int) -> bool:
    """Whether going from ``before`` to ``after`` passed a multiple of ``every`` (never for 0)."""
    return every > 0 and after // every > before // every
