"""Throughput benchmarks: the simulator from Python (``simulator``: ``python -m qcsac.bench``)
and the learners' gradient updates (``learner``: ``python -m qcsac.bench.learner``, or
``python -m qcsac.bench --learner``)."""
