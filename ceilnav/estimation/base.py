"""The estimation seam's protocol and the paper's dead reckoning (eqs. 3 and 5, through the
motion model of :mod:`ceilnav.estimation.models`).
"""

from __future__ import annotations

import math
from typing import Protocol, runtime_checkable

import numpy as np

from ..frames import wrap_angle
from ..kinematics import forward_matrix
from ..measurement import pose_from_landmark
from ..robot import RobotParams
from .models import motion_jacobians, motion_model, wheel_twist

__all__ = ["PoseEstimator", "DeadReckoning", "wheel_twist", "motion_model", "motion_jacobians",
           "check_sensors_given"]


def check_sensors_given(gyro, compass) -> None:
    """Raise ValueError unless ``gyro`` / ``compass`` are sensor models or None (filters' input)."""
    from ..sim.sensors import Compass, Gyro

    if gyro is not None and not isinstance(gyro, Gyro):
        raise ValueError(f"gyro must be a ceilnav.sim.sensors.Gyro or None, got {gyro!r}")
    if compass is not None and not isinstance(compass, Compass):
        raise ValueError(f"compass must be a ceilnav.sim.sensors.Compass or None, "
                         f"got {compass!r}")


@runtime_checkable
class PoseEstimator(Protocol):
    """What guidance asks of a pose estimator.

    Before the first landmark is recognised the pose is expressed in an
    arbitrary frame (where the robot was when the estimator was reset): only
    its changes mean something, and ``localised`` is False.
    """

    @property
    def pose(self) -> np.ndarray:
        """Estimated world pose (x_m, y_m, theta_rad), theta wrapped to [-pi, pi)."""
        ...

    @property
    def covariance(self) -> np.ndarray | None:
        """Covariance (3, 3) of :attr:`pose`, or None for an estimator without one."""
        ...

    @property
    def localised(self) -> bool:
        """Whether a landmark has fixed the estimate in the world frame."""
        ...

    def reset(self) -> None:
        """Forget everything (a new mission)."""
        ...

    def predict(self, frame) -> np.ndarray:
        """Move the estimate to ``frame`` (a :class:`ceilnav.sim.Frame`); return the pose."""
        ...

    def correct(self, observation, landmark) -> np.ndarray:
        """Use a recognised landmark (observation with F, B; its map Landmark); return the pose."""
        ...


class DeadReckoning:
    """Odometry from the commanded steps, reset at every recognised landmark (section 4.1).

    ``predict(frame)`` takes the difference of ``frame.commanded_steps`` from
    the previous frame's, turns it into wheel angles (``steps /
    steps_per_wheel_rad``), into a body twist by eq. (3) and into a pose
    change by the exact constant-twist arc of eq. (5). The first frame after
    :meth:`reset` only sets the reference count. ``correct`` replaces the pose
    by :func:`ceilnav.measurement.pose_from_landmark`: theta = phi_i - alpha
    and the position that puts the observed landmark origin at its map
    position.

    Parameters
    ----------
    params : RobotParams, optional
        The wheel geometry and steps per radian; the paper's by default.

    References
    ----------
    Shih & Ku (2016), eqs. (3), (5), section 4.1.
    """

    def __init__(self, params: RobotParams | None = None) -> None:
        if params is not None and not isinstance(params, RobotParams):
            raise ValueError(f"params must be a RobotParams, got {params!r}")
        self.params = params or RobotParams()
        self._fwd = np.asarray(forward_matrix(self.params), dtype=float)
        self._steps_per_rad = self.params.steps_per_wheel_rad
        self.reset()

    def reset(self) -> None:
        """Forget the pose and the step reference (the next frame sets it)."""
        self._pose = (0.0, 0.0, 0.0)
        self._ref: tuple[int, int, int] | None = None
        self._localised = False

    @property
    def pose(self) -> np.ndarray:
        """Estimated pose (x_m, y_m, theta_rad); in the start frame until localised."""
        x, y, th = self._pose
        return np.array([x, y, wrap_angle(th)])

    @property
    def covariance(self) -> None:
        """None: dead reckoning carries no uncertainty model."""
        return None

    @property
    def localised(self) -> bool:
        """Whether a landmark has fixed the estimate in the world frame."""
        return self._localised

    def predict(self, frame) -> np.ndarray:
        """Integrate the steps commanded since the previous frame, eqs. (3) and (5).

        Parameters
        ----------
        frame : ceilnav.sim.Frame
            Any object with ``commanded_steps`` (cumulative int counts, (3,)).

        Returns
        -------
        numpy.ndarray, shape (3,)
            The new estimate.

        References
        ----------
        Shih & Ku (2016), eqs. (3) and (5).
        """
        try:
            s = tuple(int(v) for v in frame.commanded_steps)
        except (AttributeError, TypeError) as exc:
            raise ValueError(f"predict needs a frame with commanded_steps, got {frame!r}") from exc
        if len(s) != 3:
            raise ValueError(f"frame.commanded_steps must hold 3 counts, got {s!r}")
        if self._ref is not None and s != self._ref:
            dth = (np.array(s, dtype=float) - self._ref) / self._steps_per_rad
            self._pose = tuple(float(v) for v in motion_model(self._pose,
                                                                wheel_twist(dth, self._fwd)))
        self._ref = s
        return self.pose

    def correct(self, observation, landmark) -> np.ndarray:
        """Reset to the pose the recognised landmark gives, theta = phi_i - alpha (section 4.1).

        Parameters
        ----------
        observation : object with ``F`` and ``B`` (robot frame, metres)
        landmark : ceilnav.landmarks.Landmark
            The landmark's map pose.

        Returns
        -------
        numpy.ndarray, shape (3,)

        References
        ----------
        Shih & Ku (2016), section 4.1 and eqs. (1), (6), (7).
        """
        x, y, th = (float(v) for v in pose_from_landmark(observation, landmark))
        self._pose = (x, y, th)
        self._localised = True
        return self.pose

    def __repr__(self) -> str:
        x, y, th = self._pose
        where = "world" if self._localised else "start frame"
        return (f"DeadReckoning(pose=({x:.4f} m, {y:.4f} m, {math.degrees(th):.2f} deg), "
                f"{where})")
