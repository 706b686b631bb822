"""Following cards from frame to frame: observation helpers, tracks, association.

References
----------
.. [1] Shih & Ku (2016), sections 4.1-4.2, eqs. (6), (7), (11).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..features import landmark_frame_xy
from ..robot import RobotParams

__all__ = [
    "observation_centre",
    "observation_alpha",
    "fb_norms",
    "map_landmark",
    "default_observer",
    "default_classifier",
]


# -- observation helpers ------------------------------------------------------------
def _fb(obs) -> tuple[np.ndarray, np.ndarray]:
    return np.asarray(obs.F, dtype=float), np.asarray(obs.B, dtype=float)


def _complete(obs) -> bool:
    return bool(getattr(obs, "complete", True))


def observation_centre(obs) -> np.ndarray:
    """Landmark-frame origin in the robot frame, ``(RF + RB) / 2``, eqs. (6) and (11).

    Computed by :func:`ceilnav.features.landmark_frame_xy`, the package's one definition.

    References
    ----------
    Shih & Ku (2016), eqs. (6) and (11).
    """
    f, b = _fb(obs)
    ox, oy, _ = landmark_frame_xy(float(f[0]), float(f[1]), float(b[0]), float(b[1]))
    return np.array([ox, oy])


def observation_alpha(obs) -> float:
    """Landmark orientation in the robot frame, ``atan2(yB - yF, xB - xF)``, eq. (7).

    Computed by :func:`ceilnav.features.landmark_frame_xy`.

    References
    ----------
    Shih & Ku (2016), eq. (7).
    """
    f, b = _fb(obs)
    return landmark_frame_xy(float(f[0]), float(f[1]), float(b[0]), float(b[1]))[2]


def fb_norms(obs) -> tuple[float, float]:
    """``(||RF||_1, d = ||RF - RB||_1)`` of an observation (sections 4.1-4.2).

    References
    ----------
    Shih & Ku (2016), sections 4.1 and 4.2.
    """
    f, b = _fb(obs)
    return float(abs(f[0]) + abs(f[1])), float(abs(f[0] - b[0]) + abs(f[1] - b[1]))


@dataclass
class _Track:
    """One card followed from frame to frame (robot frame; the card does not rotate).

    ``steady`` counts the consecutive complete frames over which
    ``d = ||RF - RB||_1`` changed by at most ``tol`` (section 4.2).
    """

    centre: np.ndarray
    tol: float = 0.0
    n1: list[float] = field(default_factory=list)
    d: list[float] = field(default_factory=list)
    complete: list[bool] = field(default_factory=list)
    steady: int = 0

    def update(self, obs) -> None:
        self.centre = observation_centre(obs)
        n1, d = fb_norms(obs)
        c = _complete(obs)
        if self.d and c and self.complete[-1] and abs(d - self.d[-1]) <= self.tol:
            self.steady += 1
        else:
            self.steady = 0
        self.n1.append(n1)
        self.d.append(d)
        self.complete.append(c)


def map_landmark(route_map, symbol: str):
    """The route map's landmark ``symbol`` (KeyError naming it if absent).

    Works with :class:`ceilnav.routemap.RouteMap` (``landmark(symbol)``) and with
    any object whose ``landmarks`` is a dict by symbol or a sequence of landmarks.
    """
    getter = getattr(route_map, "landmark", None)
    if callable(getter):
        try:
            return getter(symbol)
        except (KeyError, ValueError) as exc:
            raise KeyError(str(exc.args[0]) if exc.args else f"no landmark {symbol!r}") from None
    lms = route_map.landmarks
    if isinstance(lms, dict):
        if symbol in lms:
            return lms[symbol]
    else:
        for lm in lms:
            if lm.symbol == symbol:
                return lm
    raise KeyError(f"landmark {symbol!r} is not on the route map")


def _nearest_to_centre(observations):
    """The observation nearest the robot origin, complete cards first (None if none)."""
    best, best_key = None, None
    for o in observations:
        c = observation_centre(o)
        key = (not _complete(o), float(c[0] * c[0] + c[1] * c[1]))
        if best_key is None or key < best_key:
            best, best_key = o, key
    return best


def _associate(observations, predicted: np.ndarray, gate_m: float):
    """The observation whose centre is nearest ``predicted``, within ``gate_m`` (or None)."""
    best, best_d = None, gate_m
    for o in observations:
        c = observation_centre(o)
        dd = float(math.hypot(c[0] - predicted[0], c[1] - predicted[1]))
        if dd <= best_d:
            best, best_d = o, dd
    return best


def _ahead(observations, u: np.ndarray):
    """A card ahead of the robot along the travel direction ``u`` (the nearest one)."""
    best, best_d = None, math.inf
    for o in observations:
        c = observation_centre(o)
        if c[0] * u[0] + c[1] * u[1] <= 0.0:
            continue
        dd = float(math.hypot(c[0], c[1]))
        if dd < best_d:
            best, best_d = o, dd
    return best


def default_observer(params: RobotParams) -> Callable[[np.ndarray], Sequence[Any]]:
    """The package's vision as ``observe(image) -> observations``.

    A :class:`ceilnav.vision.Tracker`: the cards' boxes are carried from frame
    to frame and the whole frame is searched again once a second (the paper's
    tracking stage, section 5.1).
    """
    from ..vision import Tracker

    return Tracker(params).update


def default_classifier(params: RobotParams | None = None) -> Callable[[Any], Any]:
    """The package's default template table as ``classify(observation) -> match or None``.

    :func:`ceilnav.recognition.default_table`: nearest neighbour over the
    feature points of the package's cards, with rejection (section 4.2).
    """
    from ..recognition import default_table

    return default_table(params).classify
