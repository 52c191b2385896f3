"""Avoidability labels of test scenarios: the search (bank, then CEM), the label file,
its cache, and the replay that proves each ``avoidable`` label.

A label file holds, per test episode k of ``qcsac.evaluate --seed S``, whether it is
``avoidable`` (with the successful actions, float32 [pedal, steering rate] per step,
and a digest of the observation at success) or ``not found`` within the budget, plus
the budget and the config digest (``qcsac.sim.config_digest``: benchmark version and
full config) it was computed for. Labels are cached under the project's cache folder
by (config digest, budget, seed, episode count); the labels of the default test set
(seed 0, 500 episodes, default config) ship with the package, so evaluation finds them
without recomputing. Labels of N episodes serve any evaluation of their first n ≤ N.
"""

from __future__ import annotations

import gzip
import hashlib
import json
import re
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from qcsac._cache import cache_dir
from qcsac._io import write_atomic
from qcsac.oracle import cem, manoeuvres
from qcsac.oracle.replay import progress_score, roll_out
from qcsac.scoring import evaluation_scenarios
from qcsac.sim import BatchSim, FirstEpisodes, Outcome, config_digest, full_config

FORMAT = 1
"""Version of the label file format."""
ORACLE_REVISION = 1
"""Bump when the search changes what it finds, so cached labels are remade."""
PACKAGED_DIR = Path(__file__).parent / "data"
"""Label files that ship with the package (the default test set's)."""
BANK_HORIZON = 200
"""Steps a bank candidate may take (10 s)."""
BANK_CHUNK = 48
"""Scenarios whose bank candidates share one batch."""

Progress = Callable[[str], None]
LABEL_METHODS = ("bank", "cem", "policy")
"""How an avoidable label was found: the search's two stages, or a committed policy's success."""
POLICY_LABELS_SUFFIX = ".policies.json"


@dataclass
class Label:
    """One scenario's label."""

    episode: int
    scenario: dict[str, Any]
    avoidable: bool
    method: str | None = None
    """"bank" or "cem" for an avoidable scenario."""
    actions: NDArray[np.float32] | None = None
    """(steps, 2) the actions that succeed."""
    final_obs_sha256: str | None = None
    """Digest of the observation the successful step reached (float32 bytes)."""
    source: dict[str, Any] | None = None
    """For method "policy": which run's policy drove it, its digest, and the commit that
    recorded it (``qcsac.oracle.policy_labels``)."""

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form; actions as float32 values, which JSON round-trips exactly."""
        d: dict[str, Any] = {"episode": self.episode, "avoidable": self.avoidable, "scenario": self.scenario}
        if self.avoidable:
            assert self.actions is not None
            d |= {
                "method": self.method,
                "steps": len(self.actions),
                "final_obs_sha256": self.final_obs_sha256,
                "actions": [[float(a), float(b)] for a, b in self.actions],
            }
            if self.source is not None:
                d["source"] = self.source
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Label:
        """A label from ``to_dict`` output."""
        actions = np.asarray(d["actions"], dtype=np.float32).reshape(-1, 2) if d["avoidable"] else None
        return cls(
            d["episode"],
            d["scenario"],
            d["avoidable"],
            d.get("method"),
            actions,
            d.get("final_obs_sha256"),
            d.get("source"),
        )


@dataclass
class Labels:
    """The labels of one set of test scenarios and what made them."""

    seed: int
    config_digest: str
    budget: dict[str, Any]
    labels: list[Label]
    timing: dict[str, float] = field(default_factory=dict)
    merged: list[str] = field(default_factory=list)
    """The policy-label files merged into these labels (none in a search's own file)."""

    def with_policy_labels(self, extra: Sequence[Label], path: Path) -> Labels:
        """These labels with each of ``extra`` in place of a not-found label of the same episode."""
        labels = list(self.labels)
        for label in extra:
            if label.episode < len(labels) and not labels[label.episode].avoidable:
                labels[label.episode] = label
        return Labels(self.seed, self.config_digest, self.budget, labels, self.timing, [*self.merged, str(path)])

    @property
    def avoidable(self) -> NDArray[np.bool_]:
        """(episodes,) the avoidable scenarios."""
        return np.array([label.avoidable for label in self.labels], dtype=bool)

    def summary(self) -> dict[str, Any]:
        """Counts: episodes, avoidable (and by method), not found, the avoidable share."""
        methods = [label.method for label in self.labels if label.avoidable]
        n = len(self.labels)
        return {
            "episodes": n,
            "avoidable": int(self.avoidable.sum()),
            "not_found": int(n - self.avoidable.sum()),
            "avoidable_fraction": float(self.avoidable.mean()) if n else 0.0,
            "by_method": {m: methods.count(m) for m in LABEL_METHODS},
        }

    def to_dict(self) -> dict[str, Any]:
        """The label file's content."""
        return {
            "format": FORMAT,
            "seed": self.seed,
            "episodes": len(self.labels),
            "config_digest": self.config_digest,
            "budget": self.budget,
            "summary": self.summary(),
            "timing_s": self.timing,
            "labels": [label.to_dict() for label in self.labels],
        }

    def first(self, episodes: int) -> Labels:
        """The labels of test episodes 0 … episodes − 1 (scenario k is the same for any count)."""
        return Labels(self.seed, self.config_digest, self.budget, self.labels[:episodes], self.timing, self.merged)

    def save(self, path: Path) -> None:
        """Writes the file atomically (a reader never sees half a file); ``.gz``: gzipped."""
        text = json.dumps(self.to_dict()) + "\n"
        write_atomic(path, gzip.compress(text.encode(), mtime=0) if path.suffix == ".gz" else text)


def load_labels(path: Path) -> Labels:
    """Labels from a file written by :meth:`Labels.save`; a wrong file is a ValueError naming it."""
    try:
        raw = Path(path).read_bytes()
        d = json.loads(gzip.decompress(raw) if raw[:2] == b"\x1f\x8b" else raw)
    except (OSError, EOFError, gzip.BadGzipFile, json.JSONDecodeError, UnicodeDecodeError) as e:
        raise ValueError(f"{path}: not a readable oracle label file ({e})") from None
    if not isinstance(d, dict) or d.get("format") != FORMAT:
        raise ValueError(f"{path}: not an oracle label file of format {FORMAT}")
    return Labels(
        d["seed"], d["config_digest"], d["budget"], [Label.from_dict(x) for x in d["labels"]], d.get("timing_s", {})
    )


def budget(cem_settings: cem.CemSettings) -> dict[str, Any]:
    """What the search may spend: a scenario not solved within it is ``not found``."""
    return {
        "revision": ORACLE_REVISION,
        "bank": {
            "candidates_per_scenario": len(manoeuvres.START_TIMES)
            * len(manoeuvres.CROSS_TRACK_GAINS)
            * len(manoeuvres.PEDAL_PROFILES)
            * 2,
            "start_times_s": list(manoeuvres.START_TIMES),
            "cross_track_gains": list(manoeuvres.CROSS_TRACK_GAINS),
            "pedal_profiles": [list(p) for p in manoeuvres.PEDAL_PROFILES],
            "horizon_steps": BANK_HORIZON,
        },
        "cem": cem_settings.to_dict(),
    }


def _cache_key(config: dict[str, Any], cem_settings: cem.CemSettings, benchmark: str) -> str:
    """What a label file's name carries: the simulator (its digest: version and config) and the budget."""
    text = json.dumps([config_digest(config, benchmark=benchmark), budget(cem_settings)], sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def cache_path(
    config: dict[str, Any], seed: int, episodes: int, cem_settings: cem.CemSettings, *, benchmark: str
) -> Path:
    """Where the labels of (version, config, seed, episodes, budget) are cached."""
    return cache_dir() / f"oracle-{_cache_key(config, cem_settings, benchmark)}-seed{seed}-n{episodes}.json"


def find_search_labels(
    seed: int,
    episodes: int,
    overrides: dict[str, Any] | None = None,
    cem_settings: cem.CemSettings | None = None,
    *,
    benchmark: str,
) -> tuple[Labels, Path] | None:
    """The search's labels that cover ``qcsac.evaluate``'s first ``episodes`` test scenarios
    of ``seed`` under this version and config (the cache, then the package's), cut to those
    episodes, with their file; or None."""
    key = _cache_key(full_config(overrides), cem_settings or cem.CemSettings(), benchmark)
    pattern = re.compile(rf"oracle-{key}-seed{seed}-n(\d+)\.json(\.gz)?")
    found = []
    for folder in (cache_dir(), PACKAGED_DIR):
        for path in sorted(folder.glob(f"oracle-{key}-seed{seed}-n*.json*")) if folder.is_dir() else []:
            match = pattern.fullmatch(path.name)
            if match and int(match.group(1)) >= episodes:
                found.append((int(match.group(1)), path))
    if not found:
        return None
    path = min(found, key=lambda item: item[0])[1]
    return load_labels(path).first(episodes), path


def policy_labels_path(labels_path: Path) -> Path:
    """The policy-label file that goes with the search's label file ``labels_path``."""
    name = labels_path.name.removesuffix(".gz").removesuffix(".json")
    return labels_path.with_name(name + POLICY_LABELS_SUFFIX)


def load_policy_labels(path: Path, labels: Labels) -> list[Label]:
    """The labels of a policy-label file, which must be of ``labels``' simulator and seed."""
    try:
        d = json.loads(Path(path).read_text())
    except (OSError, json.JSONDecodeError, UnicodeDecodeError) as e:
        raise ValueError(f"{path}: not a readable policy-label file ({e})") from None
    if not isinstance(d, dict) or d.get("format") != FORMAT:
        raise ValueError(f"{path}: not a policy-label file of format {FORMAT}")
    if d["config_digest"] != labels.config_digest or d["seed"] != labels.seed:
        raise ValueError(f"{path}: policy labels of another simulator or seed than the search's labels")
    return [Label.from_dict(x) for x in d["labels"]]


def find_labels(
    seed: int,
    episodes: int,
    overrides: dict[str, Any] | None = None,
    cem_settings: cem.CemSettings | None = None,
    *,
    benchmark: str,
) -> tuple[Labels, Path] | None:
    """:func:`find_search_labels`, with the policies' labels of the same scenarios merged
    in (``qcsac.oracle.policy_labels``: from the cache, then the package's); or None."""
    found = find_search_labels(seed, episodes, overrides, cem_settings, benchmark=benchmark)
    if found is None:
        return None
    labels, path = found
    key = _cache_key(full_config(overrides), cem_settings or cem.CemSettings(), benchmark)
    for folder in (cache_dir(), PACKAGED_DIR):
        for extra in (
            sorted(folder.glob(f"oracle-{key}-seed{seed}-n*{POLICY_LABELS_SUFFIX}")) if folder.is_dir() else []
        ):
            labels = labels.with_policy_labels(load_policy_labels(extra, labels), extra)
    return labels, path


def check_labels(
    labels: Labels, path: Path, episodes: int, seed: int, overrides: dict[str, Any] | None, *, benchmark: str
) -> Labels:
    """``labels`` cut to the first ``episodes`` test scenarios of ``seed``, or a ValueError naming
    ``path`` when they are another simulator's (benchmark version or config), seed's or scenarios'."""
    ours = config_digest(overrides, benchmark=benchmark)
    if labels.config_digest != ours:
        raise ValueError(
            f"{path}: labels of another simulator (config digest {labels.config_digest[:16]}, "
            f"not benchmark {benchmark} with this config's {ours[:16]})"
        )
    if labels.seed != seed or len(labels.labels) < episodes:
        raise ValueError(
            f"{path}: labels of seed {labels.seed}, {len(labels.labels)} episodes; "
            f"they do not cover --episodes {episodes} --seed {seed}"
        )
    cut = labels.first(episodes)
    if [label.scenario for label in cut.labels] != evaluation_scenarios(episodes, seed, overrides):
        raise ValueError(f"{path}: its labels are for other scenarios than --episodes {episodes} --seed {seed}")
    return cut


def labels_for(
    path: Path | None, episodes: int, seed: int, config: dict[str, Any] | None, *, benchmark: str
) -> tuple[Any, Path] | None:
    """The labels to judge with and their file: from ``path`` (which must cover these
    scenarios of this simulator, version ``benchmark``), else the cached or packaged ones, else None."""
    if path is None:
        return find_labels(seed, episodes, config, benchmark=benchmark)
    return check_labels(load_labels(path), path, episodes, seed, config, benchmark=benchmark), path


def obstacle_end(scenarios: Sequence[dict[str, Any]], config: dict[str, Any]) -> NDArray[np.float64]:
    """Each scenario's last obstacle's far face along the road [m]: past it, the car's rear has
    passed every obstacle (``config``: full)."""
    s = config["scenario"]
    far = [max((o["distance"] for o in sc["obstacles"]), default=-np.inf) for sc in scenarios]
    ends: NDArray[np.float64] = float(s["kick_plate_x"]) + np.asarray(far, dtype=np.float64)
    return ends + float(s["obstacle_length"])


def _digest(obs: NDArray[np.float32]) -> str:
    return hashlib.sha256(np.ascontiguousarray(obs, dtype=np.float32).tobytes()).hexdigest()


def _run_bank(
    scenarios: list[dict[str, Any]], config: dict[str, Any], threads: int | None, say: Progress, benchmark: str
) -> tuple[list[Label | None], list[NDArray[np.float32]]]:
    """Bank candidates for every scenario, wave by wave; the first success in bank order wins.

    Returns the labels found and, for the rest, the actions of the candidate that came
    closest (where the cross-entropy search starts).
    """
    lanes = int(config["road"]["lanes"])
    found: list[Label | None] = [None] * len(scenarios)
    best: list[tuple[float, NDArray[np.float32]]] = [(-np.inf, np.zeros((0, 2), np.float32))] * len(scenarios)
    t0 = time.perf_counter()
    for wave, starts in enumerate(manoeuvres.WAVES):
        todo = [i for i, f in enumerate(found) if f is None]
        for first in range(0, len(todo), BANK_CHUNK):
            chunk = todo[first : first + BANK_CHUNK]
            plans = [manoeuvres.bank(scenarios[i], lanes, starts) for i in chunk]
            pins = [scenarios[i] for i, plan in zip(chunk, plans) for _ in plan]
            flat = [m for plan in plans for m in plan]
            ego = np.array([scenarios[i]["ego_lane"] for i, plan in zip(chunk, plans) for _ in plan])
            r = roll_out(
                pins, manoeuvres.controller(flat, ego, config), BANK_HORIZON, config, threads, benchmark=benchmark
            )
            score = progress_score(r, obstacle_end(pins, config))
            offset = 0
            for i, plan in zip(chunk, plans):
                rows = np.arange(offset, offset + len(plan))
                offset += len(plan)
                wins = rows[r.success[rows]]
                if wins.size:
                    j = int(wins[0])
                    found[i] = Label(
                        i, scenarios[i], True, "bank", r.actions[: r.steps[j], j].copy(), _digest(r.final_obs[j])
                    )
                else:
                    j = int(rows[np.argmax(score[rows])])
                    if score[j] > best[i][0]:
                        best[i] = (float(score[j]), r.actions[: r.steps[j], j].copy())
            say(
                f"bank wave {wave + 1}/{len(manoeuvres.WAVES)}: {min(first + BANK_CHUNK, len(todo))}/{len(todo)} "
                f"scenarios, {sum(f is not None for f in found)} avoidable so far, {time.perf_counter() - t0:.0f} s"
            )
    return found, [actions for _, actions in best]


def label_scenarios(
    scenarios: list[dict[str, Any]],
    overrides: dict[str, Any] | None = None,
    seed: int = 0,
    cem_settings: cem.CemSettings | None = None,
    threads: int | None = None,
    say: Progress | None = None,
    *,
    benchmark: str,
) -> Labels:
    """Labels ``scenarios`` (test episodes 0 … n − 1) under version ``benchmark``'s rules: the
    bank, then CEM for what it missed."""
    say = say or (lambda _: None)
    settings = cem_settings or cem.CemSettings()
    config = full_config(overrides)
    t0 = time.perf_counter()
    found, starts = _run_bank(scenarios, config, threads, say, benchmark)
    t_bank = time.perf_counter() - t0
    hard = [i for i, f in enumerate(found) if f is None]
    if hard:
        say(f"cem: {len(hard)} scenarios the bank missed")
        means = [cem.initial_mean(starts[i], settings, config) for i in hard]
        results = cem.search(
            [scenarios[i] for i in hard],
            means,
            obstacle_end([scenarios[i] for i in hard], config),
            config,
            settings,
            threads,
            progress=lambda it, left: say(
                f"cem: iteration {it}/{settings.iterations}, {left} still open, {time.perf_counter() - t0:.0f} s"
            ),
            benchmark=benchmark,
        )
        for i, res in zip(hard, results):
            if res.actions is not None:
                found[i] = Label(i, scenarios[i], True, "cem", res.actions, None)
    labels = [f or Label(i, scenarios[i], False) for i, f in enumerate(found)]
    fill_digests(labels, overrides, threads, benchmark=benchmark)
    total = time.perf_counter() - t0
    return Labels(
        seed,
        config_digest(config, benchmark=benchmark),
        budget(settings),
        labels,
        {"bank": round(t_bank, 1), "cem": round(total - t_bank, 1), "total": round(total, 1)},
    )


def replay(
    labels: Sequence[Label], overrides: dict[str, Any] | None = None, threads: int | None = None, *, benchmark: str
) -> tuple[NDArray[np.int8], NDArray[np.int32], NDArray[np.float32]]:
    """Plays each label's actions open-loop on a fresh env of its scenario (version ``benchmark``).

    Returns each replay's first outcome, its step and the observation it reached.
    """
    n = len(labels)
    played = play_labels(labels, overrides, threads, benchmark=benchmark)
    steps = np.where(played.running, 0, played.steps)  # 0 where the actions ran out first
    return played.outcome[:n], steps[:n], played.final_obs[:n]


def play_labels(
    labels: Sequence[Label], overrides: dict[str, Any] | None = None, threads: int | None = None, *, benchmark: str
) -> FirstEpisodes:
    """:func:`replay`'s episodes, played: each label's actions open-loop on its scenario, in
    rows 0 … n − 1 (one row for no labels), with every tally (returns included)."""
    n = len(labels)
    sim = BatchSim(max(n, 1), seed=0, config=overrides, threads=threads, benchmark=benchmark)
    obs = sim.reset(scenarios=[label.scenario for label in labels] or None)
    length = max((len(label.actions) for label in labels if label.actions is not None), default=0)
    plan = np.zeros((length, max(n, 1), 2), dtype=np.float32)
    for i, label in enumerate(labels):
        assert label.actions is not None
        plan[: len(label.actions), i] = label.actions
    return FirstEpisodes(sim, obs, lambda _, t: plan[t], horizon=length).play()


def fill_digests(labels: list[Label], overrides: dict[str, Any] | None, threads: int | None, *, benchmark: str) -> None:
    """Replays every avoidable label: it must succeed on its last action; records the final digest."""
    avoidable = [label for label in labels if label.avoidable]
    outcome, steps, final = replay(avoidable, overrides, threads, benchmark=benchmark)
    for label, o, k, obs in zip(avoidable, outcome, steps, final):
        assert label.actions is not None
        if o != Outcome.SUCCESS or k != len(label.actions):
            raise RuntimeError(f"episode {label.episode}: its actions replay to {Outcome(int(o)).label} at step {k}")
        digest = _digest(obs)
        if label.final_obs_sha256 not in (None, digest):
            raise RuntimeError(f"episode {label.episode}: the replay differs from the search's rollout")
        label.final_obs_sha256 = digest


def label_test_scenarios(
    episodes: int,
    seed: int,
    overrides: dict[str, Any] | None = None,
    cem_settings: cem.CemSettings | None = None,
    threads: int | None = None,
    say: Progress | None = None,
    use_cache: bool = True,
    *,
    benchmark: str,
) -> tuple[Labels, Path]:
    """The labels of ``qcsac.evaluate --episodes N --seed S``'s scenarios under version
    ``benchmark``, from the cache or computed and cached."""
    settings = cem_settings or cem.CemSettings()
    path = cache_path(full_config(overrides), seed, episodes, settings, benchmark=benchmark)
    if use_cache and path.is_file():
        return load_labels(path), path
    scenarios = evaluation_scenarios(episodes, seed, overrides)
    labels = label_scenarios(scenarios, overrides, seed, settings, threads, say, benchmark=benchmark)
    labels.save(path)
    return labels, path


def stderr_progress(message: str) -> None:
    """Progress lines on stderr."""
    print(message, file=sys.stderr, flush=True)
