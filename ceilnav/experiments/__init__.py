"""Experiments: the paper's 360 trials and Table 1, what lies beyond them, the leg studies.

The paper (section 5.1) tests every one of its 36 landmarks from 10 orientations
with the robot directly underneath, 360 trials, and reports 100 % accuracy;
Table 1 lists each landmark's nearest neighbour among the templates and the
1-norm distance to it. This package reruns that experiment on the package's
synthetic camera (:class:`ceilnav.camera.CeilingCamera`), then goes past it:

* **degradation sweeps** (:func:`degradation_sweep`) -- accuracy against sensor
  noise, defocus blur, illumination gain, ceiling height (image scale +-10 %),
  the landmark's offset from the image centre, and partial views (the card cut
  by the image border);
* the **same sweeps for an ArUco marker** (:func:`aruco_sweep`) of the same
  footprint (``cv2.aruco`` ``DICT_4X4_50``), rendered by the same camera with
  the same degradations (:func:`aruco_design`, :data:`ARUCO_COLOURS`);
* **rejection** (:func:`rejection_experiment`): blue and yellow things that are
  not landmarks, and damaged cards (occluders over part of the glyph), must be
  rejected, not misnamed.

Every trial ends in one of three outcomes: *correct* (the landmark is named
with its own symbol), *rejected* (nothing is named) or *misnamed* (another
symbol is named). Functions take a seeded :class:`numpy.random.Generator`,
return plain arrays in frozen dataclasses and never plot; the figures of
:mod:`ceilnav.figures.recognition` draw them. The trials run on
:func:`ceilnav.studies.run_trials`: pass ``workers=N`` or any
``concurrent.futures`` executor to spread them; the results are the same.

Modules, by concern: :mod:`.trials` (the per-trial log), :mod:`.table1`,
:mod:`.aruco` (the comparison markers), :mod:`.scenes` (a trial's config and
the trial itself), :mod:`.paper`, :mod:`.sweeps`, :mod:`.rejection`,
:mod:`.invariance`, :mod:`.ceiling_rates` (cards and ArUco on the
ceilings of :mod:`ceilnav.ceilings`), :mod:`.settings` (the seeds and sizes of the figures and
notebooks), :mod:`.report` (the ``recognize`` subcommand's text) and
:mod:`.bench` (the ``bench`` subcommand's vision timings). The experiments'
names are importable from ``ceilnav.experiments``; what their results files
keep (:class:`~.sweeps.SweepCounts`, :class:`~.rejection.RejectionCounts`, for
:mod:`ceilnav.results`) from their modules.

The studies of the guidance live beside them and are imported from their own
modules (they need the physics sandbox): :mod:`.legs` (the leg studies and the
two design charts), :mod:`.ekf` (the EKF's consistency runs and cost) and
:mod:`.physics` (the sandbox's floors and profiles).

References
----------
.. [1] Shih & Ku (2016), section 3 (eqs. 6-8), section 4.1 (theta = phi - alpha),
   section 4.2 (the distance delta), section 5.1 and Table 1.
"""

from ..recognition import default_table
from .aruco import ARUCO_COLOURS, ARUCO_DICTIONARY, aruco_design, aruco_glyph_mask, detect_aruco
from .bench import bench_vision, format_bench
from .ceiling_rates import (
    CEILING_DEGRADATION,
    CEILING_SEED,
    CEILING_VIEWS,
    CeilingRates,
    aruco_recogniser,
    ceiling_rates,
)
from .invariance import (
    DEMO_DEGRADATION,
    InvarianceResult,
    demo_camera,
    demo_frame,
    pose_invariance,
)
from .paper import PaperResult, paper_experiment
from .rejection import (
    NON_LANDMARK_KINDS,
    RejectionResult,
    rejection_experiment,
    unknown_landmark_experiment,
)
from .report import recognize_main
from .settings import (
    PAPER_SEED,
    REJECTION_PER_KIND,
    REJECTION_SEED,
    SWEEP_ORIENTATIONS,
    SWEEP_SEED,
)
from .sweeps import (
    SWEEPS,
    SweepResult,
    SweepSpec,
    aruco_sweep,
    degradation_sweep,
    format_sweep,
    scale_invariant_sweep,
    sweep_frames,
    sweep_pair,
)
from .table1 import PAPER_TABLE1, Table1, format_table1, table1
from .trials import (
    CORRECT,
    MISNAMED,
    REJECTED,
    Trials,
    _trials,  # noqa: F401  (tests build a log by hand)
    confusion_matrix,
)

__all__ = [
    "bench_vision",
    "format_bench",
    "CORRECT",
    "REJECTED",
    "MISNAMED",
    "PAPER_TABLE1",
    "Trials",
    "PaperResult",
    "SweepSpec",
    "SWEEPS",
    "SweepResult",
    "Table1",
    "InvarianceResult",
    "RejectionResult",
    "ARUCO_COLOURS",
    "ARUCO_DICTIONARY",
    "aruco_design",
    "aruco_glyph_mask",
    "detect_aruco",
    "default_table",
    "table1",
    "paper_experiment",
    "degradation_sweep",
    "aruco_sweep",
    "sweep_pair",
    "sweep_frames",
    "scale_invariant_sweep",
    "rejection_experiment",
    "unknown_landmark_experiment",
    "NON_LANDMARK_KINDS",
    "pose_invariance",
    "demo_camera",
    "demo_frame",
    "DEMO_DEGRADATION",
    "confusion_matrix",
    "format_table1",
    "format_sweep",
    "recognize_main",
    "SWEEP_SEED",
    "SWEEP_ORIENTATIONS",
    "PAPER_SEED",
    "REJECTION_SEED",
    "REJECTION_PER_KIND",
    "CeilingRates",
    "ceiling_rates",
    "aruco_recogniser",
    "CEILING_DEGRADATION",
    "CEILING_SEED",
    "CEILING_VIEWS",
]
