"""``python -m qcsac.bench``: the simulator's throughput (``--learner``: the learners')."""

import sys

from qcsac.bench.simulator import main

sys.exit(main())
