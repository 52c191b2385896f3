"""The learners of the paper's section III: QC-SAC and its baselines SAC, BC-SAC and BC.

QC-SAC's elements are small named pieces switched by :class:`TrainSettings`:
QCO (:mod:`qcsac.learn.qco`), QNfD (:mod:`qcsac.learn.qnfd`), SDDU
(:mod:`qcsac.learn.sddu`) and FER (:mod:`qcsac.learn.fer`), so an ablation is a flag.
"""

from qcsac.learn.settings import ABLATIONS, METHODS, TrainSettings

__all__ = ["ABLATIONS", "METHODS", "TrainSettings"]
