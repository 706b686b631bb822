"""The landmark measurement model and its inverse: F and B from a pose, a pose from F and B.

A landmark card of known map pose, seen from the robot, gives the blue and
yellow centres F and B in the robot frame (eqs. 1, 6, 7):

- :func:`fb_world_to_robot` is the measurement model ``h(pose_world)`` over
  one robot or N (leading axis), with its analytic Jacobian
  :func:`fb_world_to_robot_jacobian` (the filters' ``Hx`` and ``HJacobian``);
  :func:`fb_robot` and :func:`fb_robot_jacobian` are their checked forms for
  one robot and a :class:`~ceilnav.landmarks.Landmark`;
- :func:`pose_from_landmark` is its inverse, the paper's localisation at a
  landmark: theta = phi_i - alpha (section 4.1) and the position that puts
  the observed landmark-frame origin at its map position.
- :func:`observed_fb` reads an observation's F and B as the ``z`` of both.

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

__all__ = ["pose_from_landmark", "pose_from_fb", "observed_fb", "fb_robot", "fb_robot_jacobian",
           "landmark_fb_world", "fb_world_to_robot", "fb_world_to_robot_jacobian"]


def observed_fb(observation) -> np.ndarray:
    """An observation's F and B as ``(x_F, y_F, x_B, y_B)`` (4,), robot frame, metres.

    Raises
    ------
    ValueError
        If ``observation`` has no numeric ``F`` and ``B`` (an ``Observation`` or
        ``FeaturePoints`` has them).
    """
    try:
        return np.array([*(float(v) for v in observation.F), *(float(v) for v in observation.B)])
    except (AttributeError, TypeError, ValueError) as exc:
        raise ValueError(f"an observation needs F and B (robot frame, m), got {observation!r}"
                         ) from exc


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
        z = observed_fb(observation)
    except ValueError as exc:
        raise ValueError(
            "pose_from_landmark expects an observation with F and B (an Observation or "
            f"FeaturePoints) and a Landmark, got {observation!r} and {landmark!r}"
        ) from exc
    return pose_from_fb(z, landmark)


def pose_from_fb(z_fb, landmark) -> np.ndarray:
    """:func:`pose_from_landmark` from the observed ``(x_F, y_F, x_B, y_B)`` (robot frame, m).

    References
    ----------
    Shih & Ku (2016), section 4.1 and eqs. (1), (6), (7).
    """
    try:
        fx, fy, bx, by = (float(v) for v in z_fb)
        phi, lx, ly = float(landmark.phi_rad), float(landmark.x_m), float(landmark.y_m)
    except (AttributeError, TypeError, ValueError) as exc:
        raise ValueError(
            "pose_from_fb expects (x_F, y_F, x_B, y_B) and a Landmark, got "
            f"{z_fb!r} and {landmark!r}") from exc
    ox, oy, alpha = landmark_frame_xy(fx, fy, bx, by)  # eqs. (6)-(7)
    theta = wrap_angle(phi - alpha)
    c, s = math.cos(theta), math.sin(theta)
    return np.array([lx - (c * ox - s * oy), ly - (s * ox + c * oy), theta])


def landmark_fb_world(landmark) -> np.ndarray:
    """A card's blue and yellow centres in the world, ``(x_F, y_F, x_B, y_B)`` (4,), metres.

    From its map pose and design (:attr:`ceilnav.landmarks.Landmark.F_world`, ``B_world``).
    """
    try:
        return np.concatenate([np.asarray(landmark.F_world, dtype=float),
                               np.asarray(landmark.B_world, dtype=float)])
    except AttributeError as exc:
        raise ValueError(f"landmark must be a Landmark (with F_world, B_world), got {landmark!r}"
                         ) from exc


def fb_world_to_robot(fb_world, pose_world) -> np.ndarray:
    """The measurement model h over one robot or N: world F and B seen from the robot frame.

    ``h(pose) = R(theta)^T ([F_w, B_w] - (x, y))``, eq. (1) inverted. No
    validation (the filters' per-frame path); :func:`fb_robot` is the
    checked form for one robot and a :class:`~ceilnav.landmarks.Landmark`.

    Parameters
    ----------
    fb_world : array_like, (4,) or (N, 4)
        ``(x_F, y_F, x_B, y_B)`` of the card in the world, metres.
    pose_world : array_like, (3,) or (N, 3)
        Robot pose(s) (x, y, theta).

    Returns
    -------
    numpy.ndarray, (..., 4)
        ``(x_F, y_F, x_B, y_B)`` in the robot frame, metres.

    References
    ----------
    Shih & Ku (2016), eqs. (1), (6), (7).
    """
    fb = np.asarray(fb_world, dtype=float)
    pose = np.asarray(pose_world, dtype=float)
    c, s = np.cos(pose[..., 2]), np.sin(pose[..., 2])
    ax, ay = fb[..., 0] - pose[..., 0], fb[..., 1] - pose[..., 1]
    qx, qy = fb[..., 2] - pose[..., 0], fb[..., 3] - pose[..., 1]
    return np.stack([c * ax + s * ay, -s * ax + c * ay, c * qx + s * qy, -s * qx + c * qy],
                    axis=-1)


def fb_world_to_robot_jacobian(fb_world, pose_world) -> np.ndarray:
    """Jacobian of :func:`fb_world_to_robot` with respect to the pose (x, y, theta), (..., 4, 3).

    For a world point ``q`` seen at ``p = R(theta)^T (q - t)``:
    ``dp/dt = -R(theta)^T`` and ``dp/dtheta = (p_y, -p_x)``.

    References
    ----------
    Shih & Ku (2016), eq. (1).
    """
    pose = np.asarray(pose_world, dtype=float)
    z = fb_world_to_robot(fb_world, pose)
    c, s = np.cos(pose[..., 2]), np.sin(pose[..., 2])
    jac = np.empty((*z.shape[:-1], 4, 3))
    for i in (0, 1):
        jac[..., 2 * i, 0], jac[..., 2 * i, 1], jac[..., 2 * i, 2] = -c, -s, z[..., 2 * i + 1]
        jac[..., 2 * i + 1, 0], jac[..., 2 * i + 1, 1] = s, -c
        jac[..., 2 * i + 1, 2] = -z[..., 2 * i]
    return jac


def fb_robot(pose_world, landmark) -> np.ndarray:
    """The measurement model h: where a landmark's F and B appear in the robot frame.

    ``h(pose) = R(theta)^T ([F_w, B_w] - (x, y))``, eq. (1) inverted, with
    ``F_w``, ``B_w`` the card's blue and yellow centres in the world (from its
    map pose and design): :func:`fb_world_to_robot` for one robot.
    :func:`pose_from_landmark` is its inverse.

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
    return fb_world_to_robot(landmark_fb_world(landmark), as_pose(pose_world))


def fb_robot_jacobian(pose_world, landmark) -> np.ndarray:
    """Jacobian of :func:`fb_robot` with respect to the pose (x, y, theta), shape (4, 3).

    References
    ----------
    Shih & Ku (2016), eq. (1).
    """
    return fb_world_to_robot_jacobian(landmark_fb_world(landmark), as_pose(pose_world))
