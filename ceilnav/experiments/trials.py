"""Trial bookkeeping: the per-trial log every recognition experiment returns, and its checks.

Every trial ends in one of three outcomes: *correct* (the landmark is named
with its own symbol), *rejected* (nothing is named) or *misnamed* (another
symbol is named). :class:`Trials` holds one row per trial in plain read-only
arrays.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..landmarks import SYMBOLS, CardDesign

__all__ = ["CORRECT", "REJECTED", "MISNAMED", "Trials", "confusion_matrix"]

#: Trial outcomes.
CORRECT, REJECTED, MISNAMED = "correct", "rejected", "misnamed"


@dataclass(frozen=True, eq=False)
class Trials:
    """Per-trial log of a recognition experiment (plain arrays, one entry per trial).

    Attributes
    ----------
    truth : numpy.ndarray of str, shape (n,)
        Symbol of the landmark in the frame; ``""`` for a scene without one.
    predicted : numpy.ndarray of str, shape (n,)
        Symbol named for the landmark (the observation nearest its true
        position); ``""`` when nothing was named (rejected). For a scene without
        a landmark, the first symbol named anywhere in the frame.
    distance_m : numpy.ndarray of float, shape (n,)
        Template distance of the named symbol (metres, 1-norm over the eight
        feature coordinates); NaN when nothing was named or the detector has no
        distance (ArUco).
    detected : numpy.ndarray of bool, shape (n,)
        The detector found a candidate near the landmark (any candidate in the
        frame for a scene without a landmark), named or not.
    level : numpy.ndarray of float, shape (n,)
        The sweep level of the trial (NaN outside sweeps).
    orientation_rad : numpy.ndarray of float, shape (n,)
        Angle of the card's x-axis in the robot frame.
    n_spurious : numpy.ndarray of int, shape (n,)
        Symbols named elsewhere in the frame (not at the landmark).
    complete : numpy.ndarray of bool, shape (n,)
        The observation at the landmark was flagged ``complete`` by the vision
        (ArUco: detected).
    true_distance_m : numpy.ndarray of float, shape (n,)
        Template distance from the observation to the *true* symbol's template,
        named or not (NaN without an observation, for ArUco and non-landmarks):
        compare with the acceptance radius to see why a card was rejected.
    """

    truth: np.ndarray
    predicted: np.ndarray
    distance_m: np.ndarray
    detected: np.ndarray
    level: np.ndarray
    orientation_rad: np.ndarray
    n_spurious: np.ndarray
    complete: np.ndarray
    true_distance_m: np.ndarray

    @property
    def n(self) -> int:
        """Number of trials."""
        return int(self.truth.size)

    @property
    def outcome(self) -> np.ndarray:
        """Per trial :data:`CORRECT`, :data:`REJECTED` or :data:`MISNAMED`."""
        out = np.full(self.n, MISNAMED, dtype=object)
        out[self.rejected] = REJECTED
        out[self.correct] = CORRECT
        return out.astype(str)

    @property
    def correct(self) -> np.ndarray:
        """Boolean (n,): named with its own symbol."""
        return (self.predicted != "") & (self.predicted == self.truth)

    @property
    def rejected(self) -> np.ndarray:
        """Boolean (n,): nothing named."""
        return self.predicted == ""

    @property
    def misnamed(self) -> np.ndarray:
        """Boolean (n,): a wrong symbol named (for a non-landmark: any symbol)."""
        return (self.predicted != "") & (self.predicted != self.truth)

    @property
    def accuracy(self) -> float:
        """Fraction of trials named correctly."""
        return float(self.correct.mean()) if self.n else float("nan")

    def select(self, mask) -> Trials:
        """The trials where ``mask`` (boolean, (n,)) is True."""
        m = np.asarray(mask, dtype=bool)
        if m.shape != (self.n,):
            raise ValueError(f"mask must be a boolean array of shape ({self.n},), got {m.shape}")
        return Trials(*(getattr(self, f)[m] for f in _TRIAL_FIELDS))


_TRIAL_FIELDS = (
    "truth", "predicted", "distance_m", "detected", "level", "orientation_rad", "n_spurious",
    "complete", "true_distance_m",
)


def _per_level(mask: np.ndarray, level: np.ndarray, levels: np.ndarray) -> np.ndarray:
    """Mean of ``mask`` over the trials at each of ``levels``, (k,)."""
    return np.array([mask[level == lv].mean() for lv in levels])


def _trials(rows: list[tuple]) -> Trials:
    cols = list(zip(*rows, strict=True)) if rows else [()] * len(_TRIAL_FIELDS)
    dtypes = (str, str, float, bool, float, float, int, bool, float)
    arrays = []
    for col, dt in zip(cols, dtypes, strict=True):
        a = np.array(col, dtype=dt) if col else np.zeros(0, dtype=dt)
        a.setflags(write=False)
        arrays.append(a)
    return Trials(*arrays)


def confusion_matrix(trials: Trials, symbols: str = SYMBOLS) -> np.ndarray:
    """Counts of (true symbol, named symbol), with a last column for "rejected".

    Parameters
    ----------
    trials : Trials
        A log whose ``truth`` values are in ``symbols``.
    symbols : str
        Row and column order.

    Returns
    -------
    numpy.ndarray of int, shape (len(symbols), len(symbols) + 1)
        ``m[i, j]`` trials of ``symbols[i]`` named ``symbols[j]``; ``m[i, -1]``
        rejected. Names outside ``symbols`` (e.g. an ArUco id >= 36) are not counted.

    Raises
    ------
    ValueError
        If a trial's true symbol is not in ``symbols``.
    """
    index = {s: i for i, s in enumerate(symbols)}
    m = np.zeros((len(symbols), len(symbols) + 1), dtype=int)
    for t, p in zip(trials.truth, trials.predicted, strict=True):
        if t not in index:
            raise ValueError(f"trial truth {t!r} is not one of the symbols {symbols!r}")
        if p == "":
            m[index[t], -1] += 1
        elif p in index:
            m[index[t], index[p]] += 1
    return m




def _match_fields(match) -> tuple[str, float]:
    """(symbol, distance in metres) of a recognition match; ("", nan) for None."""
    if match is None:
        return "", float("nan")
    return str(match.symbol), float(match.distance_m)


# -- argument checks shared by the experiments --------------------------------------------
def _check_symbols(symbols: str, design: CardDesign) -> str:
    if not isinstance(symbols, str) or not symbols:
        raise ValueError(f"symbols must be a non-empty string of SYMBOLS, got {symbols!r}")
    for s in symbols:
        design.check_symbol(s)
    return symbols
