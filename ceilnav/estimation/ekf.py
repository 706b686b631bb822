"""The extended Kalman filter of the estimation seam (the only module that imports filterpy)."""


from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..frames import angle_residual, exp_twist, wrap_angle
from ..kinematics import forward_matrix
from ..measurement import fb_robot_jacobian, pose_from_landmark
from ..robot import RobotParams
from .base import _twist_coefficients, check_sensors_given, motion_model, wheel_twist

__all__ = ["EkfParams", "EkfEstimator", "UpdateRecord", "chi2_gate"]


# -- the extended Kalman filter ---------------------------------------------------------
def chi2_gate(prob: float, dof: int) -> float:
    """The chi-square quantile ``x`` with ``P(chi2_dof <= x) = prob`` (dof 1, 2, 3 or 4).

    Closed-form cdfs (``erf`` for odd, the Poisson sum for even dof) inverted
    by bisection: the gate of a Mahalanobis distance without importing scipy.
    """
    if dof not in (1, 2, 3, 4) or not 0.0 < prob < 1.0:
        raise ValueError(f"chi2_gate needs 0 < prob < 1 and dof in 1..4, got {prob!r}, {dof!r}")

    def cdf(x: float) -> float:
        if dof == 1:
            return math.erf(math.sqrt(x / 2))
        if dof == 3:
            return math.erf(math.sqrt(x / 2)) - math.sqrt(2 * x / math.pi) * math.exp(-x / 2)
        k = dof // 2
        return 1.0 - math.exp(-x / 2) * sum((x / 2) ** i / math.factorial(i) for i in range(k))

    lo, hi = 0.0, 200.0
    for _ in range(100):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if cdf(mid) < prob else (lo, mid)
    return 0.5 * (lo + hi)


@dataclass(frozen=True)
class EkfParams:
    """Noise model and gates of :class:`EkfEstimator`.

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
                     "fb_noise_m",
                     "gyro_bias_sd_rad_s"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not (
                    math.isfinite(v) and v >= 0):
                raise ValueError(f"EkfParams.{name} must be a finite number >= 0, got {v!r}")
        if self.fb_noise_m <= 0:
            raise ValueError(f"EkfParams.fb_noise_m must be > 0, got {self.fb_noise_m!r}")
        if not (isinstance(self.gate_prob, float) and 0.5 < self.gate_prob < 1.0):
            raise ValueError(f"EkfParams.gate_prob must be in (0.5, 1), got {self.gate_prob!r}")


@dataclass(frozen=True)
class UpdateRecord:
    """One measurement offered to the filter: its innovation and whether the gate let it in.

    Attributes
    ----------
    t_s : float
        Time of the frame it came with (NaN for ``correct`` without a frame).
    kind : str
        ``"landmark"`` (F and B of a card) or ``"compass"``.
    symbol : str or None
        The card (None for the compass).
    nis : float
        Normalised innovation squared ``y^T S^-1 y`` (the Mahalanobis distance squared).
    dof : int
        Its degrees of freedom (4 for a card, 1 for the compass).
    accepted : bool
        Whether the update was applied.
    reason : str
        ``"gated"``, ``"accepted"``, ``"localised"`` (the first card: a reset),
        ``"ambiguous"`` or ``"already used"``.
    """

    t_s: float
    kind: str
    symbol: str | None
    nis: float
    dof: int
    accepted: bool
    reason: str


class EkfEstimator:
    """EKF over (x, y, theta) [+ gyro bias] on filterpy's ``ExtendedKalmanFilter``.

    Predict (every frame): the commanded step increments through eqs. (3)
    and (5) (:func:`motion_model`), process noise from the wheel travel
    (:class:`EkfParams`). With a gyro the heading change is the gyro's
    ``sum((w - b) dt)`` and the wheels give only the translation; the bias
    ``b`` is a state. A compass reading in the frame is an update of theta
    (angle-wrapped residual, chi-square gate of 1 dof).

    Update (``correct``): the observed F and B of a named card against
    :func:`ceilnav.measurement.fb_robot` at the card's map pose, with
    :func:`ceilnav.measurement.fb_robot_jacobian`, gated by the Mahalanobis
    distance of the innovation (chi-square, 4 dof): a misrecognised or
    swapped card is rejected, not followed. The first card localises the
    filter (:func:`ceilnav.measurement.pose_from_landmark`, covariance
    ``(H^T R^-1 H)^-1``). :meth:`correct_in_view` updates from every complete
    card in view, each associated with the map card whose predicted F, B are
    nearest in Mahalanobis distance (uniquely inside the gate).

    Parameters
    ----------
    params : RobotParams, optional
    ekf : EkfParams, optional
    gyro : ceilnav.sim.sensors.Gyro, optional
        The gyro's noise model (the frames must carry ``readings["gyro_rad_s"]``);
        None: heading from the wheels.
    compass : ceilnav.sim.sensors.Compass, optional
        The compass's noise (``readings["compass_rad"]``); None: no compass updates.
    estimate_gyro_bias : bool
        Carry the gyro bias as a fourth state (True).

    Attributes
    ----------
    updates : list of UpdateRecord
        Every measurement offered since :meth:`reset` (for NIS and gating checks).

    References
    ----------
    Shih & Ku (2016), eqs. (1), (3), (5)-(7), section 4.1.
    """

    def __init__(self, params: RobotParams | None = None, ekf: EkfParams | None = None, *,
                 gyro=None, compass=None, estimate_gyro_bias: bool = True) -> None:
        from filterpy.kalman import ExtendedKalmanFilter

        if params is not None and not isinstance(params, RobotParams):
            raise ValueError(f"params must be a RobotParams, got {params!r}")
        if ekf is not None and not isinstance(ekf, EkfParams):
            raise ValueError(f"ekf must be an EkfParams, got {ekf!r}")
        check_sensors_given(gyro, compass)
        self.params = params or RobotParams()
        self.ekf = ekf or EkfParams()
        self.gyro, self.compass = gyro, compass
        self._fwd = tuple(tuple(float(v) for v in row) for row in forward_matrix(self.params))
        self._m = np.array(self._fwd)
        self._steps_per_rad = self.params.steps_per_wheel_rad
        self._bias = gyro is not None and bool(estimate_gyro_bias)
        self._n = 4 if self._bias else 3
        self._r_fb = np.eye(4) * self.ekf.fb_noise_m ** 2
        self._gate4 = chi2_gate(self.ekf.gate_prob, 4)
        self._gate1 = chi2_gate(self.ekf.gate_prob, 1)
        self._kf = ExtendedKalmanFilter(dim_x=self._n, dim_z=4)
        self._fb_cache: dict[int, tuple] = {}
        self.reset()

    # -- the protocol ----------------------------------------------------------------
    def reset(self) -> None:
        """Forget everything: pose 0 in the start frame, zero covariance, bias prior."""
        self._kf.x = np.zeros(self._n)
        self._kf.P = np.zeros((self._n, self._n))
        if self._bias:
            self._kf.P[3, 3] = self.ekf.gyro_bias_sd_rad_s ** 2
        self._ref: tuple[float, float, float] | None = None
        self._dw_prev = (0.0, 0.0, 0.0)
        self._localised = False
        self._t = math.nan
        self._used: set[str] = set()
        self.updates: list[UpdateRecord] = []

    @property
    def pose(self) -> np.ndarray:
        """Estimated pose (x_m, y_m, theta_rad), theta wrapped; start frame until localised."""
        x = self._kf.x
        return np.array([float(x[0]), float(x[1]), wrap_angle(float(x[2]))])

    @property
    def covariance(self) -> np.ndarray:
        """Covariance (3, 3) of :attr:`pose`."""
        return np.array(self._kf.P[:3, :3], dtype=float)

    @property
    def state(self) -> np.ndarray:
        """The whole state (x, y, theta[, gyro bias rad/s])."""
        return np.array(self._kf.x, dtype=float)

    @property
    def state_covariance(self) -> np.ndarray:
        """Covariance of :attr:`state`."""
        return np.array(self._kf.P, dtype=float)

    @property
    def localised(self) -> bool:
        """Whether a landmark has fixed the estimate in the world frame."""
        return self._localised

    def predict(self, frame) -> np.ndarray:
        """Move the estimate to ``frame``: eqs. (3) and (5), gyro and compass where present.

        References
        ----------
        Shih & Ku (2016), eqs. (3) and (5).
        """
        try:
            s = tuple(float(v) for v in frame.commanded_steps)
        except (AttributeError, TypeError) as exc:
            raise ValueError(f"predict needs a frame with commanded_steps, got {frame!r}") from exc
        if len(s) != 3:
            raise ValueError(f"frame.commanded_steps must hold 3 counts, got {s!r}")
        readings = getattr(frame, "readings", {}) or {}
        self._t = float(getattr(frame, "time_s", math.nan))
        self._used = set()
        if self._ref is not None:
            self._propagate([(s[i] - self._ref[i]) / self._steps_per_rad for i in range(3)],
                            readings)
        self._ref = s
        if self.compass is not None and self._localised and "compass_rad" in readings:
            self._compass_update(float(np.asarray(readings["compass_rad"]).reshape(-1)[0]))
        return self.pose

    def _propagate(self, dw: list[float], readings) -> None:
        """Eqs. (3) and (5) with their Jacobians; process noise from wheel travel (and gyro).

        ``P <- F P F^T + G diag(sd^2) G^T`` (+ the gyro's white noise along the
        heading column and its bias walk), with ``F`` and ``G`` those of
        :func:`ceilnav.estimation.motion_jacobians`. Plain floats: ``F`` is the identity but for
        its heading (and bias) column, so the product takes a few dozen
        multiplications (numpy's 4 x 4 products cost more in calls than in arithmetic).
        """
        kf, n, ep = self._kf, self._n, self.ekf
        x = kf.x
        gyro_w = readings.get("gyro_rad_s") if self.gyro is not None else None
        use_gyro = gyro_w is not None and len(gyro_w) > 0
        prev, self._dw_prev = self._dw_prev, tuple(dw)
        if not use_gyro and not any(dw):
            return
        a, b, w = wheel_twist(dw, self._fwd)
        frac, floor, slip = ep.wheel_noise_frac, ep.wheel_noise_floor_rad, ep.start_stop_slip_rad
        var = []
        for d, p in zip(dw, prev, strict=True):
            sd = frac * abs(d) + (floor if d else 0.0)
            if slip and abs(d - p) > 0.25 * max(abs(d), abs(p)):
                sd = math.hypot(sd, slip)
            var.append(sd * sd)
        T = 0.0
        if use_gyro:
            dt = np.asarray(readings["gyro_dt_s"], dtype=float)
            T = float(dt.sum())
            bias = float(x[3]) if self._bias else 0.0
            w = float((np.asarray(gyro_w, dtype=float) * dt).sum()) - bias * T
        x0, y0, th = float(x[0]), float(x[1]), float(x[2])
        new = motion_model((x0, y0, th), (a, b, w))
        # motion_jacobians in floats: F_x's heading column (fa, fb) and F_xi = R(theta) J(xi)
        dx, dy, _ = exp_twist(a, b, w)
        c, s = math.cos(th), math.sin(th)
        fa, fb = -s * dx - c * dy, c * dx - s * dy
        sc, cc, dsc, dcc = _twist_coefficients(w)
        j02, j12 = a * dsc - b * dcc, a * dcc + b * dsc
        xi_rows = ((c * sc - s * cc, -c * cc - s * sc, c * j02 - s * j12),
                   (s * sc + c * cc, -s * cc + c * sc, s * j02 + c * j12),
                   (0.0, 0.0, 1.0))
        (m00, m01, m02), (m10, m11, m12), (m20, m21, m22) = self._fwd
        v0, v1, v2 = var
        # G = F_xi[:, :rows] M[:rows] (with a gyro the wheels give the translation only)
        # and Q = G diag(var) G^T, rows 0 and 1 (row 2 of F_xi is (0, 0, 1))
        (r00, r01, r02), (r10, r11, r12) = xi_rows[0], xi_rows[1]
        g00, g01, g02 = r00 * m00 + r01 * m10, r00 * m01 + r01 * m11, r00 * m02 + r01 * m12
        g10, g11, g12 = r10 * m00 + r11 * m10, r10 * m01 + r11 * m11, r10 * m02 + r11 * m12
        if use_gyro:
            g20 = g21 = g22 = 0.0
        else:
            g00, g01, g02 = g00 + r02 * m20, g01 + r02 * m21, g02 + r02 * m22
            g10, g11, g12 = g10 + r12 * m20, g11 + r12 * m21, g12 + r12 * m22
            g20, g21, g22 = m20, m21, m22
        a0, a1, a2 = g00 * v0, g01 * v1, g02 * v2
        b0, b1, b2 = g10 * v0, g11 * v1, g12 * v2
        c0, c1, c2 = g20 * v0, g21 * v1, g22 * v2
        q00, q01, q02 = a0 * g00 + a1 * g01 + a2 * g02, a0 * g10 + a1 * g11 + a2 * g12, \
            a0 * g20 + a1 * g21 + a2 * g22
        q11, q12 = b0 * g10 + b1 * g11 + b2 * g12, b0 * g20 + b1 * g21 + b2 * g22
        q22 = c0 * g20 + c1 * g21 + c2 * g22
        e0, e1 = r02, r12                            # F_xi's heading column (e0, e1, 1)
        u0 = u1 = u2 = 0.0                           # F's bias column: -T (e0, e1, 1)
        if use_gyro:
            k = self.gyro.noise_density_rad_s_rthz ** 2 * T
            q00, q01, q02 = q00 + e0 * e0 * k, q01 + e0 * e1 * k, q02 + e0 * k
            q11, q12, q22 = q11 + e1 * e1 * k, q12 + e1 * k, q22 + k
            if self._bias:
                u0, u1, u2 = -T * e0, -T * e1, -T
        p = kf.P.tolist()
        if n == 4:
            (p00, p01, p02, p03), (_, p11, p12, p13), (p20, p21, p22, p23), \
                (p30, p31, p32, p33) = p
            # F P, then (F P) F^T; F = [[1, 0, fa, u0], [0, 1, fb, u1], [0, 0, 1, u2], [0, 0, 0, 1]]
            f00, f01, f02, f03 = (p00 + fa * p20 + u0 * p30, p01 + fa * p21 + u0 * p31,
                                  p02 + fa * p22 + u0 * p32, p03 + fa * p23 + u0 * p33)
            f11, f12, f13 = (p11 + fb * p21 + u1 * p31, p12 + fb * p22 + u1 * p32,
                             p13 + fb * p23 + u1 * p33)
            f22, f23 = p22 + u2 * p32, p23 + u2 * p33           # (the lower triangle by symmetry)
            s00 = f00 + fa * f02 + u0 * f03 + q00
            s01 = f01 + fb * f02 + u1 * f03 + q01
            s02 = f02 + u2 * f03 + q02
            s11 = f11 + fb * f12 + u1 * f13 + q11
            s12 = f12 + u2 * f13 + q12
            s22 = f22 + u2 * f23 + q22
            s03, s13, s23 = f03, f13, f23
            s33 = p33 + (self.gyro.bias_walk_rad_s_rts ** 2 * T if use_gyro else 0.0)
            out = [[s00, s01, s02, s03], [s01, s11, s12, s13], [s02, s12, s22, s23],
                   [s03, s13, s23, s33]]
            x_new = np.array([*new, float(x[3])])
        else:
            (p00, p01, p02), (_, p11, p12), (p20, p21, p22) = p
            f00, f01, f02 = p00 + fa * p20, p01 + fa * p21, p02 + fa * p22
            f11, f12 = p11 + fb * p21, p12 + fb * p22
            s00 = f00 + fa * f02 + q00
            s01 = f01 + fb * f02 + q01
            s11 = f11 + fb * f12 + q11
            out = [[s00, s01, f02 + q02], [s01, s11, f12 + q12], [f02 + q02, f12 + q12, p22 + q22]]
            x_new = np.array(new)
        kf.x = x_new
        kf.P = np.array(out)

    def correct(self, observation, landmark) -> np.ndarray:
        """Update from a named card (F, B at its map pose), gated; the first card localises.

        Parameters
        ----------
        observation : object with ``F`` and ``B`` (robot frame, metres)
        landmark : ceilnav.landmarks.Landmark

        Returns
        -------
        numpy.ndarray, shape (3,)
            The pose (unchanged if the gate rejected the card).

        References
        ----------
        Shih & Ku (2016), eqs. (1), (6), (7) and section 4.1.
        """
        z = _z_fb(observation)
        sym = str(getattr(landmark, "symbol", "?"))
        if not self._localised:
            self._localise(observation, landmark)
            self.updates.append(UpdateRecord(self._t, "landmark", sym, 0.0, 4, True, "localised"))
            self._used.add(sym)
        elif sym in self._used:
            self.updates.append(UpdateRecord(self._t, "landmark", sym, math.nan, 4, False,
                                             "already used"))
        else:
            self._landmark_update(z, landmark, sym)
        return self.pose

    def correct_in_view(self, observations, landmarks) -> list[UpdateRecord]:
        """Update from every complete card in view, associated by its predicted F and B.

        Each complete observation goes to the map card with the smallest
        Mahalanobis distance of the innovation, if that is inside the gate and
        no other card is (an ambiguous one is not used). Nothing happens
        before the filter is localised.

        Returns
        -------
        list of UpdateRecord
            One per complete observation (accepted or why not).
        """
        out: list[UpdateRecord] = []
        if not self._localised:
            return out
        x, y = float(self._kf.x[0]), float(self._kf.x[1])
        # cards farther than this cannot be in view (the view's half-diagonal is ~0.2 m)
        reach = 1.0 + 3.0 * math.sqrt(float(self._kf.P[0, 0] + self._kf.P[1, 1]))
        lms = tuple(lm for lm in landmarks if math.hypot(lm.x_m - x, lm.y_m - y) <= reach)
        for obs in observations:
            if not bool(getattr(obs, "complete", True)):
                continue
            z = _z_fb(obs)
            tried = [self._innovation(z, lm) for lm in lms]
            scored = sorted((t[0], i) for i, t in enumerate(tried))
            inside = [(d2, i) for d2, i in scored if d2 <= self._gate4]
            if not inside:
                rec = UpdateRecord(self._t, "landmark", None, scored[0][0] if scored else math.nan,
                                   4, False, "gated")
            elif len(inside) > 1:
                rec = UpdateRecord(self._t, "landmark", None, inside[0][0], 4, False, "ambiguous")
            else:
                lm = lms[inside[0][1]]
                sym = str(lm.symbol)
                if sym in self._used:
                    rec = UpdateRecord(self._t, "landmark", sym, inside[0][0], 4, False,
                                       "already used")
                else:
                    rec = self._landmark_update(z, lm, sym, log=False, tried=tried[inside[0][1]])
            self.updates.append(rec)
            out.append(rec)
        return out

    # -- the updates -------------------------------------------------------------------
    def _world_fb(self, lm) -> tuple[float, float, float, float]:
        """F and B of a card in the world, cached per card (the card's design is fixed)."""
        key = id(lm)
        hit = self._fb_cache.get(key)
        if hit is None or hit[0] is not lm:
            f, b = np.asarray(lm.F_world, dtype=float), np.asarray(lm.B_world, dtype=float)
            hit = (lm, (float(f[0]), float(f[1]), float(b[0]), float(b[1])))
            self._fb_cache[key] = hit
        return hit[1]

    def _h_fb(self, x, lm) -> np.ndarray:
        """:func:`ceilnav.measurement.fb_robot` on the cached world points (eq. 1 inverted)."""
        fx, fy, bx, by = self._world_fb(lm)
        px, py, th = float(x[0]), float(x[1]), float(x[2])
        c, s = math.cos(th), math.sin(th)
        ax, ay, qx, qy = fx - px, fy - py, bx - px, by - py
        return np.array([c * ax + s * ay, -s * ax + c * ay, c * qx + s * qy, -s * qx + c * qy])

    def _H_fb(self, x, lm) -> np.ndarray:
        """:func:`ceilnav.measurement.fb_robot_jacobian`, padded for the bias state."""
        return self._jacobian(x, self._h_fb(x, lm))

    def _jacobian(self, x, z) -> np.ndarray:
        """:meth:`_H_fb` given the predicted F, B ``z`` at ``x``."""
        c, s = math.cos(float(x[2])), math.sin(float(x[2]))
        h = np.zeros((4, self._n))
        h[0, :3] = (-c, -s, z[1])
        h[1, :3] = (s, -c, -z[0])
        h[2, :3] = (-c, -s, z[3])
        h[3, :3] = (s, -c, -z[2])
        return h

    def _innovation(self, z, lm) -> tuple[float, np.ndarray, np.ndarray]:
        """``(d2, H, h)`` of card ``lm`` at the current state.

        The innovation's Mahalanobis distance squared, the Jacobian and the predicted F, B.
        """
        x, P = self._kf.x, self._kf.P
        zp = self._h_fb(x, lm)
        h = self._jacobian(x, zp)
        y = z - zp
        s = h @ P @ h.T + self._r_fb
        return float(y @ np.linalg.solve(s, y)), h, zp

    def _landmark_update(self, z, lm, sym: str, log: bool = True, tried=None) -> UpdateRecord:
        """The gated update from card ``lm``; ``tried``: its :meth:`_innovation`, if known."""
        d2, h, zp = tried if tried is not None else self._innovation(z, lm)
        ok = d2 <= self._gate4
        if ok:   # H and h(x) at the state they were worked out at (filterpy asks for both)
            self._kf.update(z, lambda _x: h, lambda _x: zp, R=self._r_fb)
            self._used.add(sym)
        rec = UpdateRecord(self._t, "landmark", sym, d2, 4, ok, "accepted" if ok else "gated")
        if log:
            self.updates.append(rec)
        return rec

    def _compass_update(self, z: float) -> None:
        n = self._n
        h = np.zeros((1, n))
        h[0, 2] = 1.0
        r = np.array([[self.compass.noise_rad ** 2]])
        y = float(angle_residual(z, float(self._kf.x[2])))
        s = float(self._kf.P[2, 2] + r[0, 0])
        d2 = y * y / s
        ok = d2 <= self._gate1
        if ok:
            self._kf.update(np.array([z]), lambda x: h, lambda x: np.array([x[2]]), R=r,
                            residual=lambda a, b: np.atleast_1d(angle_residual(a[0], b[0])))
        self.updates.append(UpdateRecord(self._t, "compass", None, d2, 1, ok,
                                         "accepted" if ok else "gated"))

    def _localise(self, observation, landmark) -> None:
        pose = pose_from_landmark(observation, landmark)
        h = fb_robot_jacobian(pose, landmark)
        p0 = np.linalg.inv(h.T @ h) * self.ekf.fb_noise_m ** 2
        x = np.array(self._kf.x, dtype=float)
        x[:3] = pose
        p = np.array(self._kf.P, dtype=float)
        p[:3, :] = 0.0
        p[:, :3] = 0.0
        p[:3, :3] = p0
        self._kf.x, self._kf.P = x, p
        self._localised = True

    def __repr__(self) -> str:
        x, y, th = self.pose
        sx, sy, st = np.sqrt(np.diag(self.covariance))
        return (f"EkfEstimator(pose=({x:.4f} m, {y:.4f} m, {math.degrees(th):.2f} deg), "
                f"std=({1e3 * sx:.1f} mm, {1e3 * sy:.1f} mm, {math.degrees(st):.2f} deg), "
                f"gyro={self.gyro is not None}, compass={self.compass is not None})")


def _z_fb(observation) -> np.ndarray:
    try:
        return np.array([*(float(v) for v in observation.F), *(float(v) for v in observation.B)])
    except (AttributeError, TypeError, ValueError) as exc:
        raise ValueError(f"an observation needs F and B (robot frame, m), got {observation!r}"
                         ) from exc
