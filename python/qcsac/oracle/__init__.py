"""The avoidability oracle: which test scenarios can be driven to success at all.

The paper judged from video that 87 of QC-SAC's 91 failures were unavoidable. Here a
privileged planner decides it: it sees the whole scenario and plays candidate action
sequences on exact copies of the simulator (envs reset to the same pinned scenario,
many candidates in one Rust batch). A scenario is ``avoidable`` when a candidate
succeeds, with that candidate's actions as the proof (they replay to success bit for
bit), or ``not found`` within the stated budget: a lower bound on avoidability, never
a proof of the opposite.

Search, in order: a bank of scripted manoeuvres (:mod:`qcsac.oracle.manoeuvres`:
counter-steer, target lane, timing, pedal profile), then the cross-entropy method
(:mod:`qcsac.oracle.cem`) over piecewise-constant road-wheel-angle targets and pedal
for what the bank missed. ``python -m qcsac.oracle`` labels ``qcsac.evaluate``'s test
scenarios (:mod:`qcsac.oracle.labels`).
"""

from qcsac.oracle.labels import Label, Labels, find_labels, label_scenarios, load_labels

__all__ = ["Label", "Labels", "find_labels", "label_scenarios", "load_labels"]
