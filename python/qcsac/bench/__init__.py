"""Measurements against references: the simulator's throughput from Python (``simulator``:
``python -m qcsac.bench``), the learners' gradient updates (``learner``: ``python -m
qcsac.bench.learner``, or ``python -m qcsac.bench --learner``), a long run's memory and
checkpoint size (``footprint``: ``python -m qcsac.bench.footprint``) and Stable-Baselines3's
SAC at our SAC's settings (``sb3_sac``: ``python -m qcsac.bench.sb3_sac``)."""
