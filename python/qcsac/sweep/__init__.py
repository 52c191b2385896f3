"""Sweeps: many independent training runs, on this machine's cores or on a Ray cluster.

``python -m qcsac.sweep --root DIR`` runs a grid (``--methods`` × ``--ablations`` ×
``--seeds``; ablations apply to QC-SAC only) or the argument sets of a ``--file``
(JSON list or TOML ``[[run]]`` tables), each as its own ``python -m qcsac.train`` in
``DIR/NAME`` (:mod:`qcsac.sweep.grid` names them: ``qcsac-full-s0``, ``sac-s1``, plus a
digest of other settings). ``--set KEY=VALUE ...`` gives a setting to every run.

- Local (default): at most ``--workers`` runs at once (default: the machine's cores),
  each with ``--threads`` torch threads (default 1), output in ``DIR/NAME/train.log``.
- Resumable: the run folder decides (:mod:`qcsac.sweep.rundir`): a finished run is
  skipped, an unfinished one resumes from its checkpoint (``train --resume``), a new one
  starts. A broken run (train exits non-zero) is reported with its log's last lines;
  the others go on. Raising ``--set episodes=N`` on a rerun extends the finished runs.
- One progress view of all runs (:mod:`qcsac.sweep.progress`); ``--json PATH``: each
  run's name, args, state, exit code, wall time, episodes, last held-out success, and
  totals (:mod:`qcsac.sweep.report`).
- ``--backend ray [--address ADDR]``: the same run function as Ray tasks of one CPU
  each (:mod:`qcsac.sweep.ray_backend`); the driver reads the run folders, so a
  multi-node cluster needs ``--root`` on a filesystem shared by every node.

Exit status: 0 when every run finished, 1 when one broke, 130 when interrupted (the
running runs stopped with checkpoints), 2 for a mistake in the command (nothing runs).
See docs/sweeps.md.
"""

from qcsac.sweep.grid import RunSpec, expand_grid, read_file
from qcsac.sweep.runner import RunResult, execute

__all__ = ["RunResult", "RunSpec", "execute", "expand_grid", "read_file"]
