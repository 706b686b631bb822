"""Study settings: the seeds and sizes behind the figures, the notebooks and the README.

:mod:`ceilnav.figures.recognition` and ``notebooks/03_recognition.ipynb`` run
their experiments with these, so a figure and the notebook cell beside it
show the same trials.
"""

from __future__ import annotations

__all__ = ["SWEEP_SEED", "SWEEP_ORIENTATIONS", "PAPER_SEED", "REJECTION_SEED",
           "REJECTION_PER_KIND"]

#: Seed of the degradation sweeps (:func:`~ceilnav.experiments.sweep_pair`).
SWEEP_SEED = 2026
#: Headings per card and level in those sweeps (36 x 3 = 108 trials per level and method).
SWEEP_ORIENTATIONS = 3
#: Seed of the paper's experiment (36 landmarks x 10 orientations).
PAPER_SEED = 360
#: Seed of the rejection experiment.
REJECTION_SEED = 17
#: Scenes per non-landmark kind in the rejection experiment.
REJECTION_PER_KIND = 12
