"""One view of every run of a sweep, from the run folders alone (so it works the same for
Ray tasks on other nodes, given a shared root).

A line per run: its state (queued, running — its log was written since the sweep began
—, finished, broken, interrupted, pending), episodes done of its target from
``metrics.csv``, env steps, env steps per second of training time and the last held-out
success. On a terminal the block is redrawn in place (about once a second); otherwise
one totals line is printed every ``every_s`` seconds and one line when a run ends, with
the last lines of its log when it broke.
"""

from __future__ import annotations

import shutil
import sys
import time
from collections.abc import Sequence
from typing import TextIO

from qcsac import run_folder
from qcsac.sweep import rundir
from qcsac.sweep.grid import RunSpec
from qcsac.sweep.runner import RunResult

REDRAW_S = 1.0
ORDER = ("running", "broken", "interrupted", "queued", "pending", "finished")
"""Which runs a terminal too small for all of them shows first."""
TOTALS = ("finished", "running", "queued", "broken", "interrupted", "pending")


class ProgressView:
    """The sweep's progress on ``stream``."""

    def __init__(self, specs: Sequence[RunSpec], stream: TextIO | None = None, every_s: float = 30.0) -> None:
        """``every_s``: seconds between totals lines when ``stream`` is not a terminal (0: none)."""
        self.specs = list(specs)
        self.stream = stream if stream is not None else sys.stderr
        self.tty = self.stream.isatty()
        self.every_s = every_s
        self.started_at = time.time()
        self.readers = {s.name: run_folder.MetricsFollower(s.out) for s in self.specs}
        self.results: dict[str, RunResult] = {}
        self._drawn = 0
        self._last = time.monotonic()
        self._width = max((len(s.name) for s in self.specs), default=4)

    def record(self, result: RunResult) -> None:
        """A run ended (or was skipped as finished)."""
        self.results[result.name] = result
        if not self.tty and result.began_as != "finished":
            self._print(self.result_line(result))

    def refresh(self, force: bool = False) -> None:
        """Redraws (terminal) or prints the totals line (otherwise) when it is time, or if ``force``."""
        now = time.monotonic()
        if self.tty and (force or now - self._last >= REDRAW_S):
            self._redraw()
            self._last = now
        elif not self.tty and (force or (self.every_s > 0 and now - self._last >= self.every_s)):
            self._print(self.totals_line())
            self._last = now

    def close(self) -> None:
        """The final state, and what each broken run said last."""
        self.refresh(force=True)
        self._drawn = 0  # the final block stays on screen
        if self.tty:
            for result in self.results.values():
                if result.state == "broken":
                    self._print(self.result_line(result))

    def state(self, spec: RunSpec) -> str:
        """The run's state as the view shows it."""
        if spec.name in self.results:
            return self.results[spec.name].state
        try:
            written = (spec.out / run_folder.LOG).stat().st_mtime
        except OSError:
            return "queued"
        return "running" if written >= self.started_at - 1.0 else "queued"

    def run_line(self, spec: RunSpec) -> str:
        """One run: name, state, episodes, env steps, steps/s, held-out success."""
        progress = self.readers[spec.name].read()
        state = self.state(spec)
        result = self.results.get(spec.name)
        if result is not None and result.began_as == "finished":
            state = "finished (skipped)"
        rate = progress.steps_per_s
        line = (
            f"{spec.name:<{self._width}}  {state:<18} {f'{progress.episodes}/{spec.target_episodes}':>15} ep "
            f"{progress.env_steps:>10} steps {'-' if rate is None else f'{rate:.0f}':>7} steps/s"
        )
        evaluation = rundir.held_out(spec.out)
        if evaluation is not None:
            line += f"  held-out {evaluation['success_rate']:.3f} (ep {evaluation['episode']})"
        return line

    def totals_line(self) -> str:
        """Counts of runs by state, episodes done of all targets, and the running runs' speed."""
        counts = dict.fromkeys(TOTALS, 0)
        done = target = 0
        rate = 0.0
        for spec in self.specs:
            state = self.state(spec)
            counts[state] += 1
            progress = self.readers[spec.name].read()
            done += progress.episodes
            target += spec.target_episodes
            if state == "running" and progress.steps_per_s is not None:
                rate += progress.steps_per_s
        elapsed = time.time() - self.started_at
        states = ", ".join(f"{counts[s]} {s}" for s in TOTALS if counts[s] or s in ("finished", "running"))
        return (
            f"sweep {elapsed:.0f} s: {len(self.specs)} runs: {states} | episodes {done}/{target} | {rate:.0f} steps/s"
        )

    def result_line(self, result: RunResult) -> str:
        """How a run ended, with its log's last lines when it broke."""
        line = f"{result.name}: {result.state}"
        if result.exit_code is not None:
            line += f" (exit {result.exit_code}, {result.wall_s:.0f} s)"
        if result.state == "broken":
            line += "".join(f"\n    {text}" for text in result.error) or " (no log)"
        return line

    def _lines(self) -> list[str]:
        room = max(shutil.get_terminal_size().lines - 2, 3)
        specs = self.specs
        if len(specs) > room:
            specs = sorted(specs, key=lambda s: ORDER.index(self.state(s)))[: room - 1]
        lines = [self.run_line(s) for s in specs]
        if len(specs) < len(self.specs):
            lines.append(f"… {len(self.specs) - len(specs)} more")
        return [*lines, self.totals_line()]

    def _redraw(self) -> None:
        lines = self._lines()
        up = f"\x1b[{self._drawn}F" if self._drawn else ""
        self.stream.write(up + "".join(f"\x1b[2K{line}\n" for line in lines) + "\x1b[J")
        self.stream.flush()
        self._drawn = len(lines)

    def _print(self, text: str) -> None:
        if self.tty and self._drawn:
            self.stream.write(f"\x1b[{self._drawn}F\x1b[J")
            self._drawn = 0
        print(text, file=self.stream, flush=True)
