"""A training run's folder: its file names, the one reader of each file, and how each is
rewritten (atomically, so nothing a user saved is ever half-written).

Torch-free: the sweep's driver, the study and policy loading read folders without it.

| file | what | written by |
|---|---|---|
| ``config.json`` | settings and provenance (versions, git, digests, CPU); each resume appended | train |
| ``metrics.csv`` | one row per training episode (:func:`metrics_columns`) | train |
| ``eval.jsonl`` | one periodic held-out evaluation per line | train |
| ``checkpoint.pt``, ``checkpoint.prev.pt`` | the run's whole state, and the one before | train |
| ``policy.pt`` | the deployable actor | train |
| ``summary.json`` | train's final summary, after the last checkpoint: the run is :func:`finished` | train |
| ``train.log`` | each attempt's output, after a header line | the sweep |
| ``tb/`` | TensorBoard events | train |
| ``test-eval-s{S}-n{N}.json`` | a test score of the policy (:func:`score_file_name`) | the study |

A run killed while appending (a full disk, a power cut) can leave a torn last line in
``metrics.csv`` or ``eval.jsonl``: the readers drop it with one warning naming the file,
and the next rewrite (a resume) leaves it out.
"""

from __future__ import annotations

import csv
import io
import json
import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from qcsac._io import warn, write_atomic, write_json

CONFIG = "config.json"
METRICS_FILE = "metrics.csv"
EVALS = "eval.jsonl"
CHECKPOINT = "checkpoint.pt"
POLICY = "policy.pt"
SUMMARY = "summary.json"
LOG = "train.log"
TENSORBOARD = "tb"


def previous_path(path: Path) -> Path:
    """Where the checkpoint before ``path`` is kept (``checkpoint.prev.pt``)."""
    return path.with_name(f"{path.stem}.prev{path.suffix}")


PREVIOUS_CHECKPOINT = previous_path(Path(CHECKPOINT)).name
TRAINED_FILES = (CONFIG, METRICS_FILE, EVALS, CHECKPOINT, PREVIOUS_CHECKPOINT, POLICY, SUMMARY, TENSORBOARD)
"""What training writes into a folder (and ``train --force`` removes)."""


def score_file_name(eval_seed: int, episodes: int, rescore: str | None = None) -> str:
    """The file in a run folder holding qcsac.study --evaluate's test evaluation
    (qcsac.evaluate's JSON plus ``run_episodes``, the episodes trained when scored, and
    ``policy_sha256``, the weights scored), on the run's own benchmark version; with
    ``rescore`` (``"v3"``), its re-score on that other version (``--rescore``)."""
    if rescore is not None:
        return f"{rescore}-rescore-s{eval_seed}-n{episodes}.json"
    return f"test-eval-s{eval_seed}-n{episodes}.json"


METRICS = (
    "episode",
    "env_steps",
    "updates",
    "return",
    "length",
    "outcome",
    "demo_episodes",
    "demo_transitions",
    "demo_mean_return",
    "sddu_appended",
    "alpha",
    "critic_loss",
    "actor_loss",
    "mean_c",
    "nonzero_c",
    "wall_s",
)
"""Columns of ``metrics.csv``, one row per training episode."""
ACTOR_GRADIENT_METRICS = ("actor_grad_sac", "actor_grad_demo")
"""With ``--grad-norms``, the columns after :data:`METRICS`: the episode's mean over its
updates of the L2 norm of the actor's gradient from the SAC term alone and from the
demonstration term alone."""


def metrics_columns(grad_norms: bool) -> tuple[str, ...]:
    """The columns of a run's ``metrics.csv``: :data:`METRICS`, then with ``grad_norms``
    :data:`ACTOR_GRADIENT_METRICS`."""
    return (*METRICS, *ACTOR_GRADIENT_METRICS) if grad_norms else METRICS


class RunFolderError(ValueError):
    """The run folder cannot be used as asked (it holds another run, or the flags conflict)."""


def prepare_folder(out: Path, force: bool) -> None:
    """An empty run folder: an existing run is an error unless ``force`` removes it."""
    existing = [name for name in TRAINED_FILES if (out / name).exists()]
    if existing and not force:
        raise RunFolderError(
            f"{out} already holds a run ({', '.join(existing)}); continue it with --resume {out}, "
            "or replace it with --force"
        )
    for name in existing:
        target = out / name
        shutil.rmtree(target) if target.is_dir() else target.unlink()
    out.mkdir(parents=True, exist_ok=True)


def _complete_lines(path: Path, quiet: bool) -> list[str]:
    """The file's lines; a last line without its newline (torn) is dropped, with a warning."""
    text = path.read_text(errors="replace")
    lines = text.split("\n")
    torn = lines.pop()  # "" when the file ends with a newline
    if torn and not quiet:
        warn(f"{path}: its last line is torn ({len(torn)} characters, no newline); left out")
    return lines


def read_jsonl(path: Path, quiet: bool = False) -> list[dict[str, Any]]:
    """The rows of a JSON-lines file ([] if absent). A torn last line is left out (with a
    warning unless ``quiet``: a live run may be writing it); a bad line elsewhere is a
    ValueError naming the file and line."""
    if not path.exists():
        return []
    rows = []
    for number, line in enumerate(_complete_lines(path, quiet), 1):
        try:
            row = json.loads(line)
        except json.JSONDecodeError as err:
            raise ValueError(f"{path}, line {number}: not JSON ({err.msg})") from None
        if not isinstance(row, dict):
            raise ValueError(f"{path}, line {number}: not a JSON object")
        rows.append(row)
    return rows


def _metrics_rows(header: str, lines: list[str]) -> list[dict[str, str]]:
    """The rows of complete ``metrics.csv`` lines under its ``header`` line, as text; a row
    with too few or too many fields is left out."""
    rows = csv.DictReader(io.StringIO("\n".join([header, *lines]) + "\n"))
    return [r for r in rows if None not in r.values() and None not in r]


def read_metrics(path: Path, quiet: bool = False) -> list[dict[str, str]]:
    """The rows of ``metrics.csv`` as text ([] if absent), a torn last row left out."""
    if not path.exists():
        return []
    lines = _complete_lines(path, quiet)
    return _metrics_rows(lines[0], lines[1:]) if lines else []


@dataclass
class TrainingProgress:
    """A run's last logged episode."""

    episodes: int = 0
    env_steps: int = 0
    wall_s: float = 0.0

    @property
    def steps_per_s(self) -> float | None:
        """Env steps per second over the run's whole training time (resumes included)."""
        return self.env_steps / self.wall_s if self.wall_s > 0 else None


class MetricsFollower:
    """Follows a run's ``metrics.csv`` as it grows, reading only what was appended since
    the last call (rows as :func:`read_metrics` reads them); a rewritten file (a resume
    cuts it back to the checkpoint) is read again from the start."""

    def __init__(self, out: Path) -> None:
        """Nothing is read before the first :meth:`read`."""
        self.path = out / METRICS_FILE
        self._inode: int | None = None
        self._offset = 0
        self._header: str | None = None
        self.progress = TrainingProgress()

    def read(self) -> TrainingProgress:
        """The progress as of now."""
        try:
            stat = self.path.stat()
        except OSError:
            return self.progress
        if stat.st_ino != self._inode or stat.st_size < self._offset:
            self._inode, self._offset, self._header, self.progress = stat.st_ino, 0, None, TrainingProgress()
        if stat.st_size == self._offset:
            return self.progress
        with self.path.open("rb") as f:
            f.seek(self._offset)
            chunk = f.read(stat.st_size - self._offset)
        complete = chunk[: chunk.rfind(b"\n") + 1]  # a torn last line waits for its end
        self._offset += len(complete)
        lines = complete.decode().splitlines()
        if self._header is None and lines:
            self._header = lines.pop(0)
        rows = _metrics_rows(self._header, lines) if self._header is not None and lines else []
        if rows:
            last = rows[-1]
            self.progress = TrainingProgress(
                episodes=self.progress.episodes + len(rows),
                env_steps=int(last.get("env_steps", 0)),
                wall_s=float(last.get("wall_s", 0.0)),
            )
        return self.progress


def write_metrics(path: Path, rows: list[dict[str, Any]], columns: tuple[str, ...] = METRICS) -> None:
    """Rewrites ``metrics.csv`` with ``rows`` atomically (a resume cuts it back to its checkpoint)."""
    text = io.StringIO()
    writer = csv.DictWriter(text, fieldnames=columns, lineterminator="\r\n")
    writer.writeheader()
    writer.writerows(rows)
    write_atomic(path, text.getvalue())


def trim_evals(out: Path, episodes: int) -> None:
    """Keeps the held-out evaluations up to ``episodes`` (a resume's checkpoint), atomically."""
    path = out / EVALS
    if path.exists():
        kept = [row for row in read_jsonl(path) if int(row["episode"]) <= episodes]
        write_atomic(path, "".join(json.dumps(row) + "\n" for row in kept))


def append_jsonl(path: Path, row: dict[str, Any]) -> None:
    """Appends one row (one line, one write)."""
    with path.open("a") as f:
        f.write(json.dumps(row) + "\n")


def read_json(path: Path) -> Any:
    """A JSON file's content; an unreadable one is a ValueError naming it."""
    try:
        return json.loads(path.read_text())
    except json.JSONDecodeError as err:
        raise ValueError(f"{path}: not JSON ({err.msg} at line {err.lineno})") from None


def write_config(out: Path, config: dict[str, Any]) -> None:
    """Writes ``config.json`` atomically, keys sorted."""
    write_atomic(out / CONFIG, json.dumps(config, indent=2, sort_keys=True) + "\n")


def record_resume(out: Path, settings: dict[str, Any], episode: int, provenance: dict[str, Any]) -> None:
    """``config.json`` keeps the original provenance and lists each resume with its own."""
    path = out / CONFIG
    config = read_json(path) if path.exists() else {}
    config["settings"] = settings
    config.setdefault("resumes", []).append({"episode": episode, **provenance})
    write_config(out, config)


def read_summary(out: Path) -> dict[str, Any] | None:
    """train's final summary, or None when the run never ended (or the file is damaged)."""
    try:
        data = json.loads((out / SUMMARY).read_text())
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) else None


def finished(out: Path, target_episodes: int) -> bool:
    """Whether the run in ``out`` has trained ``target_episodes`` (or more): the one test of
    "finished", for the sweep (skip it) and the study (score it)."""
    # Read from summary.json, not from metrics.csv's last row: train writes the summary only
    # after the last checkpoint and policy.pt, whereas buffered metrics rows reach the disk
    # before that final save. A run killed in between has every metrics row but an older
    # policy.pt; it is not finished (the sweep resumes it, the study waits for it).
    done = read_summary(out)
    return done is not None and int(done.get("episodes", 0)) >= target_episodes


def write_summary(path: Path, summary: dict[str, Any]) -> None:
    """train's ``--json``: written atomically, so a reader never takes half a summary for a finished run."""
    write_json(path, summary)


def policy_path(path: Path) -> Path:
    """A run folder's ``policy.pt``; any other path as it is."""
    return path / POLICY if path.is_dir() else path
