"""The paper's coordinate frames and the maps between them.

Four frames appear in the paper's Figure 1:

``world``
    the map frame (x_w, y_w) in which landmark positions and orientations are
    given; z points up to the ceiling.
``robot``
    (x_r, y_r), attached to the robot body; its pose in the world is
    ``pose_world = (x, y, theta)``.
``pixel``
    (c, r), column and row of the camera image; pixel (400, 240) is the robot
    origin, columns grow with x_r and rows grow against y_r (eq. 2).
``landmark``
    (u, v), origin midway between the blue centre F and the yellow centre B,
    u-axis from F to B (eqs. 6-8, see :mod:`ceilnav.features`).

Points are arrays whose last axis has length 2, shape (2,) or (N, 2); poses are
arrays (x, y, theta) of shape (3,). Lengths are metres; pixels only in the
``pixel`` frame.

References
----------
.. [1] Shih & Ku (2016), section 2, eqs. (1) and (2).
"""

from __future__ import annotations

import math

import numpy as np

from .robot import RobotParams

__all__ = [
    "wrap_angle",
    "angle_residual",
    "rotation_matrix",
    "as_vectors",
    "as_points",
    "as_pose",
    "robot_to_world",
    "world_to_robot",
    "pixel_to_robot",
    "robot_to_pixel",
    "compose_poses",
    "invert_pose",
    "relative_pose",
    "exp_twist",
    "compose_unwrapped",
]

_DEFAULT_PARAMS = RobotParams()


def wrap_angle(angle_rad):
    """Wrap angles to the half-open interval [-pi, pi).

    Parameters
    ----------
    angle_rad : float or array_like
        Angles in radians.

    Returns
    -------
    float or numpy.ndarray
        The same angles, wrapped.
    """
    wrapped = (np.asarray(angle_rad, dtype=float) + np.pi) % (2.0 * np.pi) - np.pi
    return float(wrapped) if np.ndim(wrapped) == 0 else wrapped


def angle_residual(a_rad, b_rad):
    """Difference ``a - b`` of two angles, wrapped to [-pi, pi).

    This is the ``residual`` hook for heading states and measurements, in the
    style of filterpy.
    """
    return wrap_angle(np.asarray(a_rad, dtype=float) - np.asarray(b_rad, dtype=float))


def rotation_matrix(theta_rad: float) -> np.ndarray:
    """The 2x2 rotation matrix of eq. (1) for an angle in radians."""
    c, s = np.cos(theta_rad), np.sin(theta_rad)
    return np.array([[c, -s], [s, c]])


def as_vectors(values, name: str, width: int) -> np.ndarray:
    """Validate a batch of vectors: a finite float array of shape (width,) or (N, width).

    Raises
    ------
    ValueError
        If ``values`` is None, not numeric, of another shape, or not finite; the
        message names ``name`` and the shape expected.
    """
    expected = f"shape ({width},) or (N, {width})"
    if values is None:
        raise ValueError(f"{name} must be an array of {expected}, got None")
    try:
        arr = np.asarray(values, dtype=float)
    except (TypeError, ValueError) as exc:
        msg = f"{name} must be numeric with {expected}, got {values!r} ({exc})"
        raise ValueError(msg) from None
    if not ((arr.ndim == 1 and arr.shape[0] == width) or (arr.ndim == 2 and arr.shape[1] == width)):
        raise ValueError(f"{name} must have {expected}, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got {arr!r}")
    return arr


def as_points(points, name: str = "points") -> np.ndarray:
    """Validate planar points: a finite float array of shape (2,) or (N, 2)."""
    return as_vectors(points, name, 2)


def as_pose(pose, name: str = "pose_world") -> np.ndarray:
    """Validate a pose (x, y, theta): a finite float array of shape (3,)."""
    arr = as_vectors(pose, name, 3)
    if arr.ndim != 1:
        raise ValueError(f"{name} must be one pose (x_m, y_m, theta_rad), got shape {arr.shape}")
    return arr


def robot_to_world(p_robot, pose_world) -> np.ndarray:
    """Map points from the robot frame to the world frame, eq. (1).

    Parameters
    ----------
    p_robot : array_like, shape (2,) or (N, 2)
        Points in the robot frame, metres.
    pose_world : array_like, shape (3,)
        Robot pose (x, y, theta) in the world frame.

    Returns
    -------
    numpy.ndarray
        The points in the world frame, same shape as ``p_robot``.

    References
    ----------
    Shih & Ku (2016), eq. (1).
    """
    p = as_points(p_robot, "p_robot")
    x, y, theta = as_pose(pose_world)
    return p @ rotation_matrix(theta).T + np.array([x, y])


def world_to_robot(p_world, pose_world) -> np.ndarray:
    """Map points from the world frame to the robot frame, inverse of eq. (1).

    References
    ----------
    Shih & Ku (2016), eq. (1).
    """
    p = as_points(p_world, "p_world")
    x, y, theta = as_pose(pose_world)
    return (p - np.array([x, y])) @ rotation_matrix(theta)


def pixel_to_robot(p_pixel, params: RobotParams | None = None) -> np.ndarray:
    """Map image pixels (c, r) to robot-frame metres, eq. (2).

    Eq. (2) in the paper is in pixels, ``x_r = c - 400`` and ``y_r = 240 - r``;
    here it is scaled by ``params.metres_per_pixel`` (1.225 mm/px) so that the
    robot frame is in metres.

    Parameters
    ----------
    p_pixel : array_like, shape (2,) or (N, 2)
        Pixel coordinates (column c, row r); sub-pixel values are allowed.
    params : RobotParams, optional
        Camera resolution and scale; the paper's by default.

    Returns
    -------
    numpy.ndarray
        Points (x_r, y_r) in metres.

    References
    ----------
    Shih & Ku (2016), eq. (2).
    """
    params = params or _DEFAULT_PARAMS
    p = as_points(p_pixel, "p_pixel")
    s = params.metres_per_pixel
    out = np.empty_like(p)
    out[..., 0] = (p[..., 0] - params.origin_col_px) * s
    out[..., 1] = (params.origin_row_px - p[..., 1]) * s
    return out


def robot_to_pixel(p_robot, params: RobotParams | None = None) -> np.ndarray:
    """Map robot-frame metres to image pixels (c, r), inverse of eq. (2).

    References
    ----------
    Shih & Ku (2016), eq. (2).
    """
    params = params or _DEFAULT_PARAMS
    p = as_points(p_robot, "p_robot")
    s = params.metres_per_pixel
    out = np.empty_like(p)
    out[..., 0] = p[..., 0] / s + params.origin_col_px
    out[..., 1] = params.origin_row_px - p[..., 1] / s
    return out


def exp_twist(a: float, b: float, c: float) -> tuple[float, float, float]:
    """SE(2) exponential: the displacement after unit time at a constant body twist.

    Integrates eq. (5) with the robot-frame velocity ``(a, b, c) = (xdot_r,
    ydot_r, thetadot)`` held constant for one unit of time: a circular arc (a
    straight line when ``c = 0``), expressed in the start frame. Plain floats
    and no validation: this is the simulators' and the estimators' per-frame
    hot path. A series replaces ``sin(c)/c`` and ``(1 - cos c)/c`` below
    ``|c| = 1e-6`` rad, where it is exact to double precision.

    Returns
    -------
    tuple of float
        ``(dx, dy, dtheta)`` in the start frame; ``dtheta = c``.

    References
    ----------
    Shih & Ku (2016), eq. (5).
    """
    if abs(c) < 1e-6:
        c2 = c * c
        sc = 1.0 - c2 / 6.0  # sin(c)/c
        cc = c / 2.0 - c * c2 / 24.0  # (1 - cos c)/c
    else:
        sc = math.sin(c) / c
        h = math.sin(0.5 * c)
        cc = 2.0 * h * h / c  # (1 - cos c)/c without cancellation
    return a * sc - b * cc, a * cc + b * sc, c


def compose_unwrapped(pose, d) -> tuple[float, float, float]:
    """``pose (+) d`` in plain floats, theta not wrapped (keeps its turns), eq. (1).

    The unvalidated core of :func:`compose_poses`, for per-frame loops and
    logs whose heading must stay continuous.

    References
    ----------
    Shih & Ku (2016), eq. (1).
    """
    x, y, th = pose
    ct, st = math.cos(th), math.sin(th)
    return (x + ct * d[0] - st * d[1], y + st * d[0] + ct * d[1], th + d[2])


def compose_poses(pose_a, pose_b) -> np.ndarray:
    """Pose composition ``a (+) b``: pose ``b``, given in frame ``a``, in ``a``'s parent frame.

    ``compose_poses(pose_world, pose_in_robot)`` gives the world pose of a frame
    whose pose in the robot frame is ``pose_in_robot``.
    """
    a = tuple(float(v) for v in as_pose(pose_a, "pose_a"))
    b = tuple(float(v) for v in as_pose(pose_b, "pose_b"))
    x, y, th = compose_unwrapped(a, b)
    return np.array([x, y, wrap_angle(th)])


def invert_pose(pose) -> np.ndarray:
    """Inverse pose: if ``pose`` is frame b in frame a, the result is frame a in frame b."""
    x, y, t = as_pose(pose, "pose")
    xy = -(np.array([x, y]) @ rotation_matrix(t))
    return np.array([xy[0], xy[1], wrap_angle(-t)])


def relative_pose(pose_a, pose_b) -> np.ndarray:
    """Pose of ``b`` expressed in the frame of ``a``, both given in a common frame."""
    return compose_poses(invert_pose(pose_a), pose_b)
