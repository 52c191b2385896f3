"""Seed studies: what a folder of training runs says, with intervals, in numbers and one figure.

``python -m qcsac.study ROOT`` reads every run folder under ROOT (as ``qcsac.train`` and
``qcsac.sweep`` write them), groups the runs by the settings in which they differ (the
seed apart), and reports per group the test success with 95% intervals, the held-out
curves and the training cost; ``--evaluate N`` first scores each run's final policy on
the N test scenarios (``qcsac.evaluate``, oracle labels included) where it has not been.
See docs/studies.md.
"""

from qcsac.study.records import RunRecord, load_runs
from qcsac.study.stats import wilson_interval
from qcsac.study.summary import GroupSummary, group_runs, summarize_groups

__all__ = ["GroupSummary", "RunRecord", "group_runs", "load_runs", "summarize_groups", "wilson_interval"]
