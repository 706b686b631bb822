"""The landmark measurement model and its inverse: F and B from a pose, a pose from F and B.

A landmark card of known map pose, seen from the robot, gives the blue and
yellow centres F and B in the robot frame (eqs. 1, 6, 7):

- :func:`fb_robot` is the measurement model ``h(pose_world, landmark)``, with
  its analytic Jacobian :func:`fb_robot_jacobian` (the EKF's ``Hx`` and
  ``HJacobian``);
- :func:`pose_from_landmark` is its inverse, the paper's localisation at a
  landmark: theta = phi_i - alpha (section 4.1) and the position that puts
  the observed landmark-frame origin at its map position.

No image code: the module needs only the frames and the landmark frame
(:func:`ceilnav.features.landmark_frame_xy`). ``ceilnav.recognition`` exports
``pose_from_landmark`` as before.

References
----------
.. [1] Shih & Ku (2016), section 4.1 and eqs. (1), (6), (7).
"""

from __future__ import annotations

import math

import numpy as np

from .features import landmark_frame_xy
from .frames import as_pose, wrap_angle

__all__ = ["pose_from_landmark", "fb_robot", "fb_robot_jacobian"]


def pose_from_landmark(observation, landmark) -> np.ndarray:
    """The robot's world pose from one observed landmark of known pose: the inverse of h.

    The heading is theta = phi_i - alpha (section 4.1), with alpha the angle of
    F -> B in the robot frame (eq. 7) and phi_i the landmark's world orientation.
    The landmark frame's origin is seen at ``origin_robot`` (eq. 6) and lies at
    ``(x_m, y_m)`` in the world, so inverting eq. (1) gives the position
    ``p = (x_m, y_m) - R(theta) origin_robot``. For F and B predicted by
    :func:`fb_robot` it returns the pose they were predicted from.

    Parameters
    ----------
    observation : Observation, FeaturePoints or any object with ``F`` and ``B``
        The landmark as seen (F and B in the robot frame, metres).
    landmark : ceilnav.landmarks.Landmark
        Its known world position ``(x_m, y_m)`` and orientation ``phi_rad``.

    Returns
    -------
    numpy.ndarray, shape (3,)
        (x_m, y_m, theta_rad) of the robot in the world frame.

    References
    ----------
    Shih & Ku (2016), section 4.1 and eqs. (1), (6), (7).
    """
    if observation is None or landmark is None:
        raise ValueError("pose_from_landmark needs an observation and a landmark, got None")
    try:
        fx, fy = (float(v) for v in observation.F)
        bx, by = (float(v) for v in observation.B)
        phi, lx, ly = float(landmark.phi_rad), float(landmark.x_m), float(landmark.y_m)
    except (AttributeError, TypeError, ValueError) as exc:
        raise ValueError(
            "pose_from_landmark expects an observation with F and B (an Observation or "
            f"FeaturePoints) and a Landmark, got {observation!r} and {landmark!r}"
        ) from exc
    ox, oy, alpha = landmark_frame_xy(fx, fy, bx, by)  # eqs. (6)-(7)
    theta = wrap_angle(phi - alpha)
    c, s = math.cos(theta), math.sin(theta)
    return np.array([lx - (c * ox - s * oy), ly - (s * ox + c * oy), theta])


def _fb_world(landmark) -> np.ndarray:
    try:
        return np.array([landmark.F_world, landmark.B_world], dtype=float)
    except AttributeError as exc:
        raise ValueError(f"landmark must be a Landmark (with F_world, B_world), got {landmark!r}"
                         ) from exc


def fb_robot(pose_world, landmark) -> np.ndarray:
    """The measurement model h: where a landmark's F and B appear in the robot frame.

    ``h(pose) = R(theta)^T ([F_w, B_w] - (x, y))``, eq. (1) inverted, with
    ``F_w``, ``B_w`` the card's blue and yellow centres in the world (from its
    map pose and design). :func:`pose_from_landmark` is its inverse.

    Parameters
    ----------
    pose_world : array_like, shape (3,)
        Robot pose (x, y, theta).
    landmark : ceilnav.landmarks.Landmark

    Returns
    -------
    numpy.ndarray, shape (4,)
        ``(x_F, y_F, x_B, y_B)`` in the robot frame, metres.

    References
    ----------
    Shih & Ku (2016), eqs. (1), (6), (7).
    """
    x, y, th = as_pose(pose_world)
    fb = _fb_world(landmark) - np.array([x, y])
    c, s = math.cos(th), math.sin(th)
    return np.array([c * fb[0, 0] + s * fb[0, 1], -s * fb[0, 0] + c * fb[0, 1],
                     c * fb[1, 0] + s * fb[1, 1], -s * fb[1, 0] + c * fb[1, 1]])


def fb_robot_jacobian(pose_world, landmark) -> np.ndarray:
    """Jacobian of :func:`fb_robot` with respect to the pose (x, y, theta), shape (4, 3).

    For a world point ``q`` seen at ``p = R(theta)^T (q - t)``:
    ``dp/dt = -R(theta)^T`` and ``dp/dtheta = (p_y, -p_x)``.

    References
    ----------
    Shih & Ku (2016), eq. (1).
    """
    z = fb_robot(pose_world, landmark)
    th = float(as_pose(pose_world)[2])
    c, s = math.cos(th), math.sin(th)
    jac = np.empty((4, 3))
    for i in (0, 1):
        px, py = z[2 * i], z[2 * i + 1]
        jac[2 * i] = (-c, -s, py)
        jac[2 * i + 1] = (s, -c, -px)
    return jac
