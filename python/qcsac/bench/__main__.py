"""``python -m qcsac.bench``: the simulator's throughput (``--learner``: the learners')."""

from qcsac.bench.simulator import main

main()
