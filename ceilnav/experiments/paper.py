"""The paper's experiment: every landmark from several orientations, the robot underneath.

References
----------
.. [1] Shih & Ku (2016), section 5.1 (360 trials, 100 %), section 4.1 (theta = phi - alpha).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import validate
from ..camera import Degradation, SceneColours
from ..frames import wrap_angle
from ..landmarks import DEFAULT_DESIGN, SYMBOLS, CardDesign, Landmark
from ..recognition import default_table
from ..robot import RobotParams
from ..vision import VisionParams
from .scenes import _CameraSpec, _run, _scene_under
from .trials import Trials, _check_symbols, confusion_matrix

__all__ = ["PaperResult", "paper_experiment"]


@dataclass(frozen=True, eq=False)
class PaperResult:
    """The paper's experiment: every landmark from several orientations, robot underneath.

    Attributes
    ----------
    trials : Trials
        One entry per (landmark, orientation).
    theta_rad : numpy.ndarray, shape (n,)
        True robot heading of each trial.
    theta_error_rad : numpy.ndarray, shape (n,)
        Heading from the landmark, theta = phi - alpha (section 4.1), minus the
        truth, wrapped to [-pi, pi); NaN where nothing was observed.
    symbols : str
        The landmarks tested.
    """

    trials: Trials
    theta_rad: np.ndarray
    theta_error_rad: np.ndarray
    symbols: str

    @property
    def accuracy(self) -> float:
        """Fraction of trials named correctly."""
        return self.trials.accuracy

    @property
    def confusion(self) -> np.ndarray:
        """:func:`confusion_matrix` of the trials over :attr:`symbols`."""
        return confusion_matrix(self.trials, self.symbols)


def paper_experiment(
    table=None,
    n_orientations: int = 10,
    rng: np.random.Generator | None = None,
    symbols: str = SYMBOLS,
    design: CardDesign = DEFAULT_DESIGN,
    degradation: Degradation | None = None,
    params: RobotParams | None = None,
    colours: SceneColours | None = None,
    vision: VisionParams | None = None,
    *,
    executor=None,
    workers: int | None = None,
    progress: bool = False,
) -> PaperResult:
    """Every landmark from ``n_orientations`` robot headings, robot directly underneath.

    The paper's section 5.1: "We had tested each landmark 10 times from
    different orientations (a total of 360 landmarks)". Here the headings of one
    landmark are evenly spaced with a random common phase; the robot stands at
    the landmark's origin (its F-B midpoint), where the paper recognises after
    the approach of eq. (11).

    Parameters
    ----------
    table : ceilnav.recognition.TemplateTable, optional
        The templates (default: :func:`default_table`, the package's own cards).
    n_orientations : int
        Headings per landmark (the paper: 10).
    rng : numpy.random.Generator
        Draws the headings' phases and the noise seeds. Required.
    symbols : str
        Landmarks to test (default all 36).
    design : CardDesign
        Card design of the landmarks shown.
    degradation : Degradation, optional
        Applied to every frame (default: clean frames).
    params, colours, vision : optional
        Camera geometry, printed colours and vision thresholds.
    executor, workers, progress : optional
        Where the trials run and whether a progress bar shows, as in
        :func:`ceilnav.studies.run_trials` (default: serial, silent); the
        result does not depend on them.

    Returns
    -------
    PaperResult
        ``len(symbols) * n_orientations`` trials, their headings and the heading
        error of theta = phi - alpha.

    Raises
    ------
    ValueError
        For a missing rng, a bad count or an unknown symbol.

    References
    ----------
    Shih & Ku (2016), section 5.1; section 4.1, theta = phi_i - alpha.
    """
    rng = validate.rng("rng", rng)
    n_orientations = validate.count("n_orientations", n_orientations)
    symbols = _check_symbols(symbols, design)
    params = params or RobotParams()
    table = default_table() if table is None else table
    scenes, phis, thetas = [], [], []
    for sym in symbols:
        phi = float(rng.uniform(-np.pi, np.pi))
        lm = Landmark(sym, float(rng.uniform(-2, 2)), float(rng.uniform(-2, 2)), phi,
                      design=design)
        cam = _CameraSpec((lm,), params, colours)
        phase = rng.uniform(0, 2 * np.pi / n_orientations)
        for k in range(n_orientations):
            theta = float(wrap_angle(phase + 2 * np.pi * k / n_orientations))
            scenes.append(_scene_under(cam, lm, theta, degradation, float("nan"),
                                       rng.integers(0, 2**31 - 1)))
            phis.append(phi)
            thetas.append(theta)
    trials, alpha = _run(scenes, "ceilnav", (table,), params, vision, executor=executor,
                         workers=workers, progress=progress)
    # theta = phi - alpha (section 4.1), NaN where nothing was observed
    errs = [float(wrap_angle((phi - a) - theta)) if np.isfinite(a) else float("nan")
            for phi, a, theta in zip(phis, alpha, thetas, strict=True)]
    th = np.array(thetas)
    er = np.array(errs)
    th.setflags(write=False)
    er.setflags(write=False)
    return PaperResult(trials, th, er, symbols)
