"""A run directory: the whole config, the per-episode metrics CSV and TensorBoard events.

On resume the CSV is rewritten atomically up to the checkpoint's episode and the
TensorBoard event files are cut back to it (rewritten atomically without the later
events), so a resumed run's logs equal an uninterrupted one's in any reader, not only in
TensorBoard's own, which honours ``purge_step``. TensorBoard's x-axis is env steps (as SB3's and most RL logs'),
the episode a scalar beside the others, with the training rate ``train/fps``.
What produced the run is ``qcsac.learn.provenance``'s.
"""

from __future__ import annotations

import csv
import os
from pathlib import Path
from typing import Any

from qcsac._io import write_atomic
from qcsac.run_folder import ACTOR_GRADIENT_METRICS, METRICS, METRICS_FILE, TENSORBOARD, read_metrics, write_metrics


def cut_back_events(folder: Path, keep_steps: int) -> None:
    """Rewrites each TensorBoard event file in ``folder`` without the events logged after env
    step ``keep_steps`` (the ones a resume logs again); files left unchanged are not touched."""
    import io

    from tensorboard.backend.event_processing.event_file_loader import RawEventFileLoader
    from tensorboard.compat.proto.event_pb2 import Event
    from tensorboard.summary.writer.record_writer import RecordWriter

    for path in sorted(folder.glob("events.out.tfevents.*")):
        # Raw records, copied as they are: the parsed loader would rewrite scalars as tensors.
        records = list(RawEventFileLoader(str(path)).Load())
        kept = [r for r in records if not (e := Event.FromString(r)).HasField("summary") or e.step <= keep_steps]
        if len(kept) == len(records):
            continue
        data = io.BytesIO()
        writer = RecordWriter(data)
        for record in kept:
            writer.write(record)
        write_atomic(path, data.getvalue())


class RunLog:
    """Appends metrics rows to ``metrics.csv`` and scalars to TensorBoard."""

    def __init__(
        self, out: Path, keep_rows: int | None, keep_steps: int | None = None, columns: tuple[str, ...] = METRICS
    ) -> None:
        """``keep_rows``, ``keep_steps``: on resume, the checkpoint's episode count and env steps
        (later rows and events are dropped); ``columns``: metrics.csv's
        (:func:`qcsac.run_folder.metrics_columns`)."""
        self.path = out / METRICS_FILE
        # On resume the rows up to the checkpoint, a torn last one left out (with a warning).
        write_metrics(self.path, read_metrics(self.path)[:keep_rows] if keep_rows is not None else [], columns)
        self.file = self.path.open("a", newline="")
        self.writer = csv.DictWriter(self.file, fieldnames=columns)
        try:
            from torch.utils.tensorboard import SummaryWriter

            # Steps are env steps: everything logged after the checkpoint's goes.
            purge = None if keep_steps is None else keep_steps + 1
            if keep_steps is not None:
                cut_back_events(out / TENSORBOARD, keep_steps)
            self.tb: Any = SummaryWriter(str(out / TENSORBOARD), purge_step=purge)
        except ImportError:  # tensorboard is a dependency; a broken install should not stop training
            self.tb = None

    def episode(self, row: dict[str, Any]) -> None:
        """One training episode."""
        self.writer.writerow(row)
        if self.tb is not None:
            step = int(row["env_steps"])
            for key in (
                "episode",
                "return",
                "length",
                "alpha",
                "critic_loss",
                "actor_loss",
                "mean_c",
                "nonzero_c",
                "demo_mean_return",
                *(k for k in ACTOR_GRADIENT_METRICS if k in row),
            ):
                value = row[key]
                if isinstance(value, (int, float)):
                    self.tb.add_scalar(f"train/{key}", value, step)

    def evaluation(self, env_steps: int, summary: dict[str, Any]) -> None:
        """A periodic held-out evaluation, at the env steps trained."""
        if self.tb is not None:
            self.tb.add_scalar("eval/success_rate", summary["success_rate"], env_steps)
            if "mean_return" in summary:
                self.tb.add_scalar("eval/mean_return", summary["mean_return"], env_steps)
            for name, count in summary["outcomes"].items():
                self.tb.add_scalar(f"eval/{name}", count, env_steps)

    def rate(self, env_steps: int, fps: float) -> None:
        """The training rate over the last episodes [env steps per second]."""
        if self.tb is not None:
            self.tb.add_scalar("train/fps", fps, env_steps)

    def flush(self) -> None:
        """Makes everything so far durable (before a checkpoint)."""
        self.file.flush()
        os.fsync(self.file.fileno())
        if self.tb is not None:
            self.tb.flush()

    def close(self) -> None:
        """Flushes and closes."""
        self.flush()
        self.file.close()
        if self.tb is not None:
            self.tb.close()
