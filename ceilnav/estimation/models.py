"""The filters' models, written once over one robot or N (a leading axis): f, F, Q and h, H, R.

Both :class:`ceilnav.estimation.EkfEstimator` (one robot, on filterpy's
``ExtendedKalmanFilter``) and :class:`ceilnav.estimation.batch.BatchEkf` (N
robots in numpy) call these functions; every array may carry a leading axis
of N robots (``x (N, n)``, ``P (N, n, n)``) or none (``x (n,)``).

The state is ``(x_m, y_m, theta_rad)``, with a gyro optionally the gyro's
bias ``b`` (rad/s) as a fourth element. One camera frame's motion input
(:class:`MotionInput`) is the wheels' angle increments (from the commanded
steps) and, with a gyro, the sum of its samples ``sum(w dt)`` over the
frame's ``T = sum(dt)``:

- the body twist is eq. (3), ``xi = M delta_wheels`` (:func:`wheel_twist`);
  with a gyro its turn is the gyro's, ``sum(w dt) - b T``, and the wheels give
  the translation only;
- the motion model is the constant-twist arc of eq. (5),
  ``pose (+) exp(xi)`` (:func:`motion_model`), with the exact Jacobians
  :func:`motion_jacobians`;
- the process noise (:meth:`MotionModel.jacobians`) is ``G diag(sd^2) G^T``
  with ``G = F_xi M`` and ``sd`` each wheel increment's standard deviation
  (:func:`wheel_increment_sd`), plus, with a gyro, its white noise along the
  heading (``density^2 T``) and the bias walk (``walk^2 T``).

Measurements (``z``, ``h(x)``, ``H``, ``R``): the card's F and B
(:func:`card_model`, eq. 1 through
:func:`ceilnav.measurement.fb_world_to_robot`), the compass's heading
(:func:`compass_model`, an angle: its residual is wrapped,
:func:`ceilnav.frames.angle_residual`) and the gyro's mean rate while the
robot stands still, which reads its bias (:func:`gyro_rate_model`; the
filters do not use it yet: a moving gyro enters the predict as an input).
:func:`card_localisation` is the first card's fix (the inverse of h and its
covariance ``(H^T H)^-1 sd^2``).

References
----------
.. [1] Shih & Ku (2016), eqs. (1), (3), (5)-(7), section 4.1.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from ..kinematics import forward_matrix
from ..measurement import fb_world_to_robot, fb_world_to_robot_jacobian, pose_from_fb
from ..robot import RobotParams
from ..validate import non_negative, positive

__all__ = ["EkfParams", "MotionInput", "MotionModel", "wheel_twist", "twist_coefficients",
           "motion_model", "motion_jacobians", "wheel_increment_sd", "card_model",
           "compass_model", "gyro_rate_model", "card_localisation", "innovation", "chi2_gate"]


@dataclass(frozen=True)
class EkfParams:
    """Noise model and gates of the EKF (:class:`ceilnav.estimation.EkfEstimator`, ``BatchEkf``).

    Parameters
    ----------
    wheel_noise_frac : float
        Standard deviation of each wheel's angle increment as a fraction of it
        (3 %): process noise that grows with wheel travel (slip, lost steps).
    wheel_noise_floor_rad : float
        Added to the standard deviation of every increment of a wheel that
        moved (2e-4 rad, about one motor step; stepping quantisation).
    start_stop_slip_rad : float
        Standard deviation of a wheel's slip where it starts or stops (0.04
        rad, 2 mm of rim): a stepper asked for the speed V at once slips until
        the body follows, whatever the move's length (the physics sandbox's
        rectangular profile slips about that much on tile). Applied in a
        frame whose increment of a wheel differs from the previous frame's by
        more than a quarter of the larger one (a start, a stop, a relative move).
    fb_noise_m : float
        Standard deviation of each coordinate of the observed F and B (robot
        frame). 0.1 mm: :func:`ceilnav.vision.observe` on rendered frames of
        the paper's camera errs by about 0.015 mm (sd, measured by
        ``tests/test_ekf.py``, which keeps it below this value); the margin
        covers degraded cameras.
    gate_prob : float
        Probability of the chi-square gate on the innovation's Mahalanobis
        distance (0.999: 18.5 for the 4 dof of F, B; 10.8 for a compass).
    gyro_bias_sd_rad_s : float
        Prior standard deviation of the gyro bias (0.2 deg/s).
    """

    wheel_noise_frac: float = 0.03
    wheel_noise_floor_rad: float = 2e-4
    start_stop_slip_rad: float = 0.04
    fb_noise_m: float = 1e-4
    gate_prob: float = 0.999
    gyro_bias_sd_rad_s: float = math.radians(0.2)

    def __post_init__(self) -> None:
        for name in ("wheel_noise_frac", "wheel_noise_floor_rad", "start_stop_slip_rad",
                     "gyro_bias_sd_rad_s"):
            non_negative(f"EkfParams.{name}", getattr(self, name))
        positive("EkfParams.fb_noise_m", self.fb_noise_m)
        if not (isinstance(self.gate_prob, float) and 0.5 < self.gate_prob < 1.0):
            raise ValueError(f"EkfParams.gate_prob must be in (0.5, 1), got {self.gate_prob!r}")


def chi2_gate(prob: float, dof: int) -> float:
    """The chi-square quantile ``x`` with ``P(chi2_dof <= x) = prob``: the gate of a
    Mahalanobis distance squared of ``dof`` degrees of freedom (``scipy.stats.chi2``).
    """
    if isinstance(dof, bool) or not isinstance(dof, (int, np.integer)) or dof < 1 or not (
            isinstance(prob, (int, float)) and 0.0 < prob < 1.0):
        raise ValueError(f"chi2_gate needs 0 < prob < 1 and a whole dof >= 1, "
                         f"got {prob!r}, {dof!r}")
    from scipy.stats import chi2

    return float(chi2.ppf(prob, int(dof)))


# -- the motion model, eqs. (3) and (5) ------------------------------------------------------
def wheel_twist(delta_wheels_rad, fwd) -> np.ndarray:
    """Body twist (robot frame) of wheel increments, eq. (3): ``xi = M delta_wheels``.

    Parameters
    ----------
    delta_wheels_rad : array_like, (3,) or (N, 3)
        Wheel angle increments (rad).
    fwd : array_like, (3, 3)
        :func:`ceilnav.kinematics.forward_matrix` of the robot.

    Returns
    -------
    numpy.ndarray, (..., 3)
        ``(a, b, w)``: the robot-frame displacement and turn of a unit-time twist.

    References
    ----------
    Shih & Ku (2016), eq. (3).
    """
    return np.asarray(delta_wheels_rad, dtype=float) @ np.asarray(fwd, dtype=float).T


def twist_coefficients(w) -> tuple[np.ndarray, ...]:
    """``sin(w)/w``, ``(1 - cos w)/w`` and their derivatives in ``w``, elementwise.

    The first two give the arc of eq. (5) (:func:`ceilnav.frames.exp_twist`),
    through ``sinc`` (exact at ``w = 0``, no series needed) and the half-angle
    form ``1 - cos w = 2 sin^2(w/2)``; the derivatives
    ``(cos w - sin(w)/w) / w`` and ``sin(w)/w - (1 - cos w)/w^2`` give its
    Jacobian (the first by its series ``-w/3`` below ``|w| = 1e-4`` rad,
    where the difference loses its digits).

    References
    ----------
    Shih & Ku (2016), eq. (5) (the heading change of one step).
    """
    w = np.asarray(w, dtype=float)
    sc = np.sinc(w / np.pi)                        # sin(w) / w
    half = np.sinc(w / (2.0 * np.pi))              # sin(w/2) / (w/2)
    cc = 0.5 * w * half * half                     # (1 - cos w) / w
    tiny = np.abs(w) < 1e-4
    dsc = np.where(tiny, -w / 3.0, (np.cos(w) - sc) / np.where(tiny, 1.0, w))
    dcc = sc - 0.5 * half * half                   # sin(w)/w - (1 - cos w)/w^2
    return sc, cc, dsc, dcc


def motion_model(pose, xi) -> np.ndarray:
    """The pose after a constant body twist ``xi``: ``pose (+) exp(xi)``, eq. (5); theta unwrapped.

    Parameters
    ----------
    pose : array_like, (3,) or (N, 3)
        (x, y, theta) in the world (or the start) frame.
    xi : array_like, (3,) or (N, 3)
        The frame's body twist ``(a, b, w)`` (:func:`wheel_twist`).

    Returns
    -------
    numpy.ndarray, (..., 3)

    References
    ----------
    Shih & Ku (2016), eq. (5).
    """
    pose, xi = np.asarray(pose, dtype=float), np.asarray(xi, dtype=float)
    a, b, w = xi[..., 0], xi[..., 1], xi[..., 2]
    sc, cc, _, _ = twist_coefficients(w)
    dx, dy = a * sc - b * cc, a * cc + b * sc
    th = pose[..., 2]
    c, s = np.cos(th), np.sin(th)
    return np.stack([pose[..., 0] + c * dx - s * dy, pose[..., 1] + s * dx + c * dy, th + w],
                    axis=-1)


def motion_jacobians(pose, xi) -> tuple[np.ndarray, np.ndarray]:
    """Jacobians of :func:`motion_model` with respect to the pose and to the twist.

    Both are exact: ``F_x = d f / d pose = I + (heading column)`` and
    ``F_xi = R(theta) J(xi)`` with ``J`` the derivative of
    :func:`ceilnav.frames.exp_twist`.

    Returns
    -------
    F_x, F_xi : numpy.ndarray, (..., 3, 3)

    References
    ----------
    Shih & Ku (2016), eq. (5).
    """
    pose, xi = np.asarray(pose, dtype=float), np.asarray(xi, dtype=float)
    a, b, w = xi[..., 0], xi[..., 1], xi[..., 2]
    sc, cc, dsc, dcc = twist_coefficients(w)
    dx, dy = a * sc - b * cc, a * cc + b * sc
    th = pose[..., 2]
    c, s = np.cos(th), np.sin(th)
    eye = np.broadcast_to(np.eye(3), (*th.shape, 3, 3))
    f_x = eye.copy()                                   # I + the heading column
    f_x[..., 0, 2] = -s * dx - c * dy
    f_x[..., 1, 2] = c * dx - s * dy
    j = eye.copy()                                     # d exp_twist / d xi
    j[..., 0, 0], j[..., 0, 1], j[..., 0, 2] = sc, -cc, a * dsc - b * dcc
    j[..., 1, 0], j[..., 1, 1], j[..., 1, 2] = cc, sc, a * dcc + b * dsc
    rot = eye.copy()                                   # R(theta)
    rot[..., 0, 0], rot[..., 0, 1], rot[..., 1, 0], rot[..., 1, 1] = c, -s, s, c
    return f_x, rot @ j


def wheel_increment_sd(dw, dw_prev, ekf: EkfParams) -> np.ndarray:
    """Standard deviation of each wheel's angle increment in a frame (rad), (..., 3).

    ``wheel_noise_frac |dw| + wheel_noise_floor_rad`` (the floor only for a
    wheel that moved), combined in quadrature with ``start_stop_slip_rad``
    where the increment differs from the previous frame's by more than a
    quarter of the larger one (:class:`EkfParams`).
    """
    dw, prev = np.asarray(dw, dtype=float), np.asarray(dw_prev, dtype=float)
    ad = np.abs(dw)
    sd = ekf.wheel_noise_frac * ad + np.where(dw != 0.0, ekf.wheel_noise_floor_rad, 0.0)
    if ekf.start_stop_slip_rad:
        jump = np.abs(dw - prev) > 0.25 * np.maximum(ad, np.abs(prev))
        sd = np.where(jump, np.hypot(sd, ekf.start_stop_slip_rad), sd)
    return sd


class MotionInput(NamedTuple):
    """One camera frame's motion input, for one robot or N.

    Attributes
    ----------
    dw : numpy.ndarray, (..., 3)
        Wheel angle increments (rad) from the commanded steps.
    dw_prev : numpy.ndarray, (..., 3)
        The previous frame's (for the start/stop slip).
    gyro_turn_rad : numpy.ndarray (...,) or None
        ``sum(w dt)`` of the frame's gyro samples; None without samples.
    gyro_dt_s : float
        ``T = sum(dt)`` of those samples (0 without).
    """

    dw: np.ndarray
    dw_prev: np.ndarray
    gyro_turn_rad: np.ndarray | None = None
    gyro_dt_s: float = 0.0

    @classmethod
    def of(cls, dw, dw_prev, gyro_rad_s=None, gyro_dt_s=None) -> MotionInput:
        """The input of a frame from its wheel increments and gyro samples ((..., m), (m,))."""
        dw = np.asarray(dw, dtype=float)
        if gyro_rad_s is None or gyro_dt_s is None or np.size(gyro_dt_s) == 0:
            return cls(dw, np.asarray(dw_prev, dtype=float))
        dt = np.asarray(gyro_dt_s, dtype=float)
        return cls(dw, np.asarray(dw_prev, dtype=float),
                   np.asarray(gyro_rad_s, dtype=float) @ dt, float(dt.sum()))


class MotionModel:
    """The filter's motion model f, its Jacobian F and the process noise Q (eqs. 3 and 5).

    Parameters
    ----------
    params : RobotParams
        The wheel geometry (:func:`ceilnav.kinematics.forward_matrix`).
    ekf : EkfParams
        The wheels' noise.
    gyro : ceilnav.sim.sensors.Gyro, optional
        With a gyro, a frame with samples turns by the gyro's ``sum(w dt) - b T``
        and the wheels give only the translation; its white noise and bias walk
        enter Q.
    bias_state : bool
        Whether the state carries the gyro bias (state dimension 4, else 3).

    References
    ----------
    Shih & Ku (2016), eqs. (3) and (5).
    """

    def __init__(self, params: RobotParams, ekf: EkfParams, gyro=None,
                 bias_state: bool = False) -> None:
        self.params, self.ekf, self.gyro = params, ekf, gyro
        self.fwd = np.asarray(forward_matrix(params), dtype=float)
        self.bias_state = gyro is not None and bool(bias_state)
        self.dim = 4 if self.bias_state else 3

    def moves(self, u: MotionInput) -> np.ndarray:
        """Whether the frame moves the state, (...,): a wheel turned or the gyro sampled."""
        if self._uses_gyro(u):
            return np.ones(np.shape(u.dw)[:-1], bool)
        return np.any(u.dw != 0.0, axis=-1)

    def _uses_gyro(self, u: MotionInput) -> bool:
        return self.gyro is not None and u.gyro_turn_rad is not None

    def twist(self, x, u: MotionInput) -> np.ndarray:
        """The frame's body twist (..., 3): eq. (3), the turn the gyro's where it sampled.

        References
        ----------
        Shih & Ku (2016), eq. (3).
        """
        xi = wheel_twist(u.dw, self.fwd)
        if self._uses_gyro(u):
            bias = np.asarray(x, dtype=float)[..., 3] if self.bias_state else 0.0
            xi[..., 2] = u.gyro_turn_rad - bias * u.gyro_dt_s
        return xi

    def f(self, x, u: MotionInput) -> np.ndarray:
        """The state after the frame: eq. (5) on the pose; the bias is unchanged.

        References
        ----------
        Shih & Ku (2016), eq. (5).
        """
        x = np.asarray(x, dtype=float)
        out = x.copy()
        out[..., :3] = motion_model(x[..., :3], self.twist(x, u))
        return out

    def jacobians(self, x, u: MotionInput) -> tuple[np.ndarray, np.ndarray]:
        """``F = df/dx`` and the process noise ``Q`` of the frame, each (..., n, n).

        ``Q = G diag(sd^2) G^T`` with ``G = F_xi M`` (rows of M for the turn
        dropped where the gyro gives it) and ``sd`` from
        :func:`wheel_increment_sd`; with gyro samples over ``T`` also
        ``density^2 T`` along F_xi's heading column and, with the bias state,
        ``F``'s bias column ``-T F_xi[:, 2]`` and its walk ``walk^2 T``.

        References
        ----------
        Shih & Ku (2016), eqs. (3) and (5).
        """
        x = np.asarray(x, dtype=float)
        f_x, f_xi = motion_jacobians(x[..., :3], self.twist(x, u))
        use_gyro = self._uses_gyro(u)
        rows = 2 if use_gyro else 3
        g = f_xi[..., :rows] @ self.fwd[:rows]
        sd = wheel_increment_sd(u.dw, u.dw_prev, self.ekf)
        lead = x.shape[:-1]
        q = np.zeros((*lead, self.dim, self.dim))
        q[..., :3, :3] = (g * sd[..., None, :] ** 2) @ np.swapaxes(g, -1, -2)
        f = np.zeros((*lead, self.dim, self.dim))
        f[..., :3, :3] = f_x
        if self.bias_state:
            f[..., 3, 3] = 1.0
        if use_gyro:
            t = u.gyro_dt_s
            col = f_xi[..., :, 2]
            q[..., :3, :3] += (col[..., :, None] * col[..., None, :]
                               * (self.gyro.noise_density_rad_s_rthz ** 2 * t))
            if self.bias_state:
                f[..., :3, 3] = -t * col
                q[..., 3, 3] = self.gyro.bias_walk_rad_s_rts ** 2 * t
        return f, q


# -- measurements ----------------------------------------------------------------------------
def card_model(x, fb_world, fb_noise_m: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A card's F and B: ``h(x)`` (..., 4), ``H`` (..., 4, n) and ``R`` (4, 4).

    h is :func:`ceilnav.measurement.fb_world_to_robot` on the pose part of the
    state ``x`` (..., n); H its Jacobian, zero in the bias column; R the
    vision's noise ``fb_noise_m^2 I``.

    References
    ----------
    Shih & Ku (2016), eqs. (1), (6), (7).
    """
    x = np.asarray(x, dtype=float)
    pose = x[..., :3]
    h = np.zeros((*x.shape[:-1], 4, x.shape[-1]))
    h[..., :3] = fb_world_to_robot_jacobian(fb_world, pose)
    return fb_world_to_robot(fb_world, pose), h, np.eye(4) * fb_noise_m ** 2


def compass_model(x, noise_rad: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The compass's heading: ``h(x) = theta`` (..., 1), ``H`` (..., 1, n), ``R`` (1, 1).

    An angle: its residual is :func:`ceilnav.frames.angle_residual`.
    """
    x = np.asarray(x, dtype=float)
    h = np.zeros((*x.shape[:-1], 1, x.shape[-1]))
    h[..., 0, 2] = 1.0
    return x[..., 2:3], h, np.array([[noise_rad ** 2]])


def gyro_rate_model(x, noise_density_rad_s_rthz: float, dt_s: float
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The gyro standing still (a zero-rate reading): ``h(x) = b`` (..., 1), ``H``, ``R``.

    While the robot does not turn, the gyro's time-weighted mean
    ``z = sum(w dt) / T`` over ``T = dt_s`` reads its bias ``b`` (the state's
    fourth element) with the white noise's variance ``density^2 / T``. For a
    state with the bias (n = 4).
    """
    x = np.asarray(x, dtype=float)
    if x.shape[-1] != 4:
        raise ValueError(f"gyro_rate_model needs a state with the gyro bias (n = 4), "
                         f"got shape {x.shape}")
    h = np.zeros((*x.shape[:-1], 1, 4))
    h[..., 0, 3] = 1.0
    return x[..., 3:4], h, np.array([[noise_density_rad_s_rthz ** 2 / positive("dt_s", dt_s)]])


def card_localisation(z_fb, landmark, fb_world, fb_noise_m: float
                      ) -> tuple[np.ndarray, np.ndarray]:
    """The first card's fix: the pose (3,) that explains ``z_fb`` and its covariance (3, 3).

    The pose is :func:`ceilnav.measurement.pose_from_fb` (theta = phi_i -
    alpha, section 4.1); its covariance ``(H^T R^-1 H)^-1 = (H^T H)^-1 sd^2``,
    with H the card's Jacobian there.

    References
    ----------
    Shih & Ku (2016), section 4.1 and eqs. (1), (6), (7).
    """
    pose = pose_from_fb(z_fb, landmark)
    h = fb_world_to_robot_jacobian(fb_world, pose)
    return pose, np.linalg.inv(h.T @ h) * fb_noise_m ** 2


def innovation(z, hx, h, p, r, residual=np.subtract) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The innovation ``y = residual(z, h(x))``, its covariance ``S = H P H^T + R`` and the
    Mahalanobis distance squared ``y^T S^-1 y`` (the gate's statistic), over one robot or N.

    Returns
    -------
    y (..., m), S (..., m, m), d2 (...,)
    """
    y = np.asarray(residual(z, hx), dtype=float)
    s = h @ p @ np.swapaxes(h, -1, -2) + r
    d2 = np.einsum("...i,...i->...", y, np.linalg.solve(s, y[..., None])[..., 0])
    return y, s, d2
