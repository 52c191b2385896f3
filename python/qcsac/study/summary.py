"""Runs grouped by what they differ in, and each group's numbers with intervals."""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass
from typing import Any

from qcsac.extras import available
from qcsac.learn.settings import RESUMABLE
from qcsac.study.records import RunRecord
from qcsac.study.stats import MIN_RUNS, iqm_interval, wilson_interval

# From MIN_RUNS (three, the paper's ablations' seeds) an interval over runs is given. With
# three the interquartile mean trims nothing (it is their mean) and a bootstrap over runs
# cannot reach past their range: read such an interval as wide and its edges as soft.

# Settings that never make runs different experiments: the seed (what a group
# pools over), what a resume may change, and what the learner derives from others.
NOT_A_FACTOR = frozenset({"seed", "resolved", *RESUMABLE})


def _value(v: Any) -> str:
    """A setting's value as one canonical text (64 and "64" differ; a dict's key order does not)."""
    return json.dumps(v, sort_keys=True)


def _label(v: Any) -> str:
    """A value as a group label shows it: text bare where it cannot pass for a number or
    another JSON value, else as JSON."""
    if isinstance(v, str):
        try:
            json.loads(v)
        except json.JSONDecodeError:
            return v
    return _value(v)


def factors(runs: list[RunRecord]) -> list[str]:
    """The settings whose values differ between runs (sorted), the seed apart."""
    keys = sorted({k for r in runs for k in r.settings} - NOT_A_FACTOR)
    return [k for k in keys if len({_value(r.settings.get(k)) for r in runs}) > 1]


def group_runs(runs: list[RunRecord], keys: list[str] | None = None) -> dict[str, list[RunRecord]]:
    """Runs by their values of ``keys`` (default: :func:`factors`), labelled
    ``key=value ...`` ("all" when nothing differs), ordered by those values (numbers
    as numbers), each group's runs in the order they come."""
    keys = factors(runs) if keys is None else keys
    unknown = [k for k in keys if all(k not in r.settings for r in runs)]
    if unknown:
        raise ValueError(f"no run has the setting {unknown[0]!r}")

    def order(r: RunRecord) -> tuple[tuple[int, float, str], ...]:
        values = [r.settings.get(k) for k in keys]
        return tuple((0, float(v), "") if isinstance(v, (int, float)) else (1, 0.0, repr(v)) for v in values)

    groups: dict[str, list[RunRecord]] = {}
    for r in sorted(runs, key=order):
        label = " ".join(f"{k}={_label(r.settings.get(k))}" for k in keys) or "all"
        groups.setdefault(label, []).append(r)
    return groups


@dataclass
class GroupSummary:
    """One group's numbers. Success counts pool the group's test episodes; the
    interval is Wilson's 95% on the pooled count (it treats the seeds' episodes as
    one sample, so it leaves out seed-to-seed variance: read it beside ``per_run``).
    With three or more scored runs and rliable installed, ``iqm`` is the interquartile
    mean of the runs' success with a bootstrap interval over runs, which holds it."""

    label: str
    runs: list[str]
    seeds: list[int]
    episodes: float
    env_steps: float
    wall_h: float
    last_held_out: float | None
    per_run: list[float | None]
    test: dict[str, Any] | None = None
    among_avoidable: dict[str, Any] | None = None
    success_per_hour: float | None = None
    iqm: dict[str, Any] | None = None

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


def _pooled(successes: int, trials: int) -> dict[str, Any]:
    lo, hi = wilson_interval(successes, trials)
    return {"success": successes, "episodes": trials, "rate": successes / trials, "ci95": [lo, hi]}


def summarize_group(label: str, runs: list[RunRecord]) -> GroupSummary:
    """The numbers of one group (see :class:`GroupSummary`)."""
    n = len(runs)
    held = [r.curve[-1].success_rate for r in runs if r.curve]
    tests = [r.test for r in runs]
    s = GroupSummary(
        label=label,
        runs=[r.name for r in runs],
        seeds=[r.seed for r in runs],
        episodes=sum(r.episodes for r in runs) / n,
        env_steps=sum(r.env_steps for r in runs) / n,
        wall_h=sum(r.wall_s for r in runs) / n / 3600,
        last_held_out=sum(held) / len(held) if held else None,
        per_run=[t["success_rate"] if t else None for t in tests],
    )
    done = [t for t in tests if t is not None]
    if len(done) == n:
        s.test = _pooled(sum(t["success"] for t in done), sum(t["episodes"] for t in done))
        if all("oracle" in t for t in done) and sum(t["oracle"]["avoidable"] for t in done) > 0:
            s.among_avoidable = _pooled(
                sum(t["oracle"]["success_on_avoidable"] for t in done), sum(t["oracle"]["avoidable"] for t in done)
            )
        if n >= MIN_RUNS and available("rliable.library"):
            s.iqm = iqm_interval([t["success_rate"] for t in done])
        hours = [r.wall_s / 3600 for r in runs]
        if all(h > 0 for h in hours):
            s.success_per_hour = sum(t["success_rate"] / h for t, h in zip(done, hours)) / n
    return s


def summarize_groups(groups: dict[str, list[RunRecord]]) -> list[GroupSummary]:
    """:func:`summarize_group` of every group, in order."""
    return [summarize_group(label, runs) for label, runs in groups.items()]
