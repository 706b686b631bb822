"""Study settings: the seeds and sizes behind the figures, the notebooks and the README.

:mod:`ceilnav.figures.recognition`, :mod:`ceilnav.results` and
``notebooks/03_recognition.ipynb`` run their experiments with these, so a figure,
its results file and the notebook cell beside it show the same trials.
"""

from __future__ import annotations

from types import MappingProxyType

__all__ = ["SWEEP_SEED", "SWEEP_ORIENTATIONS", "PAPER_SEED", "REJECTION_SEED",
           "REJECTION_PER_KIND", "QUICK_SYMBOLS", "CI_SYMBOLS", "RECOGNITION_SIZES",
           "REJECTION_SIZES"]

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
#: Symbols of the reduced sizes of the recognition studies (round, symmetric and plain
#: glyphs: the hard cases first).
QUICK_SYMBOLS = "0O8B7"
#: Symbols of the ``"ci"`` size: every fourth card of ``ceilnav.landmarks.SYMBOLS``, so
#: its rates estimate the same mix of glyphs as the full size's 36.
CI_SYMBOLS = "048CGKOSW"

#: Sizes of the sweeps' results files (:mod:`ceilnav.results`): ``"full"`` is the
#: committed one (all 36 cards), ``"ci"`` what notebook 03 re-runs to check it,
#: ``"smoke"`` the tests'. The seed is :data:`SWEEP_SEED` at every size.
RECOGNITION_SIZES = MappingProxyType({
    "full": MappingProxyType({"n_orientations": SWEEP_ORIENTATIONS, "symbols": None}),
    "ci": MappingProxyType({"n_orientations": 1, "symbols": CI_SYMBOLS}),
    "smoke": MappingProxyType({"n_orientations": 1, "symbols": QUICK_SYMBOLS}),
})
#: Sizes of the rejection experiment's results file (seed :data:`REJECTION_SEED`).
REJECTION_SIZES = MappingProxyType({
    "full": MappingProxyType({"n_per_kind": REJECTION_PER_KIND, "symbols": None}),
    "ci": MappingProxyType({"n_per_kind": 4, "symbols": CI_SYMBOLS}),
    "smoke": MappingProxyType({"n_per_kind": 2, "symbols": QUICK_SYMBOLS}),
})
