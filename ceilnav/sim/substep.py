"""The sandbox robot's substep in plain floats: motors, traction, rollers (no pymunk here).

:class:`OmniSubstep` holds the wheels' and motors' state and turns the body's
state at the start of a substep into the force and torque the body gets over
it (the model is described in :mod:`ceilnav.sim.physics`, whose
:class:`ceilnav.sim.physics.OmniBody` adds the pymunk body that integrates
them). Plain floats throughout: numpy costs more than it saves on 3-vectors.

Two implementations of the same equations, term by term and in the same order
of operations (so bit for bit the same results, ``tests/test_physics.py``):
:meth:`OmniSubstep._forces_general` for every case and
:meth:`OmniSubstep._forces_plain`, the three wheels unrolled, for the common
one (motors powered, one floor without zones or drift, rollers with drag,
static loads). :attr:`OmniSubstep.forces` is the one that applies.

References
----------
.. [1] Shih & Ku (2016), eqs. (3)-(5), section 5.2.
"""

from __future__ import annotations

import math

import numpy as np

from ..robot import RobotParams
from .floor import Floor
from .physics_params import G_M_S2, BodyParams, DriveParams, clamped_impulses, contact_model

__all__ = ["OmniSubstep"]

HALF_PI = math.pi / 2


class OmniSubstep:
    """Wheels, motors and contacts of the sandbox's robot, one substep at a time.

    Parameters
    ----------
    params : RobotParams
    pose_world : array_like, (3,)
        Start pose (x_m, y_m, theta_rad), checked here.
    body, drive, floor : BodyParams, DriveParams, Floor
    initial_steps : array_like of int, (3,)
        Commanded step counts at the start (the rotors sit there).
    """

    def __init__(self, params: RobotParams, pose_world, *, body: BodyParams | None = None,
                 drive: DriveParams | None = None, floor: Floor | None = None,
                 initial_steps=(0, 0, 0)) -> None:
        self.params = params
        self.body_params = body = body or BodyParams()
        self.drive = drive = drive or DriveParams()
        self.floor = floor or Floor()
        pose = np.asarray(pose_world, dtype=float)
        if pose.shape != (3,) or not np.all(np.isfinite(pose)):
            raise ValueError("pose_world must be three finite numbers (x_m, y_m, theta_rad), "
                             f"got {pose_world!r}")
        self._start_pose = pose
        model = self.model = contact_model(params, body)
        self._radius = model.radius_m
        self._com = model.com_robot
        self._pos = model.positions
        self._mass, self._inertia = model.mass_kg, model.inertia_kg_m2
        self._j = drive.wheel_inertia_total_kg_m2(params)
        self._s = params.steps_per_wheel_rad
        self._cmd_list = [int(x) for x in np.asarray(initial_steps, dtype=np.int64)]
        self._pos_cmd = [float(x) for x in self._cmd_list]
        self._q_list = [x / self._s for x in self._cmd_list]               # wheel angles
        self._w_list = [0.0, 0.0, 0.0]
        self._lost_list = [0, 0, 0]
        self._slip_list = [0.0, 0.0, 0.0]
        self._acc_robot = (0.0, 0.0)
        self._static_list = [float(x) for x in model.static_loads_n]
        self._loads = list(self._static_list)
        self._pos_list = [tuple(map(float, r)) for r in model.positions]
        self._load_matrix_inv = model.load_matrix_inv.tolist()
        self._a_inv: dict = {}
        self._motor_cache: dict = {}
        #: None, or a callable giving the whole-pulse count that ``_cmd_list`` stands for
        #: (worked out only when read: the substep itself never uses it)
        self._count_source = None
        self._b_list = None
        self._radius_list = [float(r) for r in self._radius]
        self._setup_fast()

    # -- state --------------------------------------------------------------------
    @property
    def wheel_angle_rad(self) -> np.ndarray:
        """What each wheel has turned (the encoders' truth), radians."""
        return np.array(self._q_list)

    @property
    def wheel_rate_rad_s(self) -> np.ndarray:
        """Wheel rates, rad/s."""
        return np.array(self._w_list)

    def _counts(self) -> list:
        """The whole-pulse count now (resolving a deferred one)."""
        if self._count_source is not None:
            self._cmd_list = self._count_source()
            self._count_source = None
        return self._cmd_list

    @property
    def commanded_steps(self) -> np.ndarray:
        """Every pulse sent so far, per motor."""
        return np.array(self._counts(), dtype=np.int64)

    @property
    def lag_steps(self) -> np.ndarray:
        """Commanded minus actual wheel angle, in motor steps (lost steps included)."""
        return np.array(self._counts()) - np.array(self._q_list) * self._s

    @property
    def lost_steps(self) -> np.ndarray:
        """Steps lost so far per wheel (pole slips, 4 steps each; signed like the command)."""
        return np.array(self._lost_list, dtype=np.int64)

    @property
    def slip_m(self) -> np.ndarray:
        """Rim travel that did not become motion of the contact point, per wheel, metres."""
        return np.array(self._slip_list)

    @property
    def normal_loads_n(self) -> np.ndarray:
        """Normal load on each wheel, newtons."""
        return np.array(self._loads)

    # -- the substep ------------------------------------------------------------------
    def _setup_fast(self) -> None:
        """Plain-float copies of the substep's constants; the choice of :attr:`forces`."""
        model = self.model
        r = model.positions - self._com
        d, n = model.directions, model.normals
        self._wheel_consts = [
            (float(d[i, 0]), float(d[i, 1]), float(n[i, 0]), float(n[i, 1]),
             float(model.k[i]), float(model.kn[i]), float(r[i, 0]), float(r[i, 1]),
             float(self._radius[i])) for i in range(3)]
        dp = self.drive
        self._powered = bool(dp.powered)
        self._visc = dp.gearbox_viscous_n_m_s
        self._coulomb = dp.gearbox_coulomb_n_m
        self._t_hold_wheel = dp.gear_efficiency * self.params.gear_ratio * dp.holding_torque_n_m
        self._inv_corner_hz = 1.0 / dp.corner_rate_hz
        self._com_height = self.body_params.com_height_m
        self._has_zones = bool(self.floor.zones)
        base = self.floor.base
        self._base3 = (base.coefficients,) * 3
        plain = (self._powered and not self._has_zones and base.drift == 0.0
                 and base.roller_mu > 0.0 and self._com_height == 0.0)
        #: ``forces(th, vwx, vwy, om, px, py, cmd_new, pos_new, dt_s)``: the world force
        #: (x, y) and torque over the substep, from the body's angle, COM velocity (world),
        #: turn rate and (used only with floor zones) position, and the commands at the
        #: substep's end (whole pulses, a list of int; the drive's progress, a list of float).
        self.forces = self._forces_plain if plain else self._forces_general
        # the plain case's per-wheel products, computed as the general case computes them
        self._neg_roller_load = [-base.roller_mu * load for load in self._static_list]
        self._mu_load = [base.mu * load for load in self._static_list]
        #: what :meth:`_forces_plain` reads of the above, in one tuple (per wheel: direction,
        #: normal, moment arms, radius, -roller_mu N, mu N)
        self._plain_consts = (self._mass, self._s, self._j, self._inertia, *(
            (*self._wheel_consts[i][:6], self._wheel_consts[i][8], self._neg_roller_load[i],
             self._mu_load[i]) for i in range(3)))

    def commands(self, commanded_steps, command_steps) -> tuple[list, list]:
        """``(cmd_new, pos_new)`` of :attr:`forces` from the arguments of ``OmniBody.step``."""
        cmd_new = (self._counts() if commanded_steps is None
                   else [int(x) for x in commanded_steps])
        self._count_source = None
        pos_new = cmd_new if command_steps is None else [float(x) for x in command_steps]
        return cmd_new, pos_new

    def _forces_plain(self, th, vwx, vwy, om, px, py, cmd_new, pos_new, dt_s):
        """:meth:`_forces_general` for powered motors on one plain floor, unrolled."""
        c, s = math.cos(th), math.sin(th)
        vx, vy = c * vwx + s * vwy, -s * vwx + c * vwy
        m, steps, j, inertia, (d0x, d0y, n0x, n0y, k0, kn0, r0, rl0, mu0), \
            (d1x, d1y, n1x, n1y, k1, kn1, r1, rl1, mu1), \
            (d2x, d2y, n2x, n2y, k2, kn2, r2, rl2, mu2) = self._plain_consts
        p0, p1, p2 = pos_new
        o0, o1, o2 = self._pos_cmd
        n0, n1, n2 = self._lost_list
        q = self._q_list
        w = self._w_list
        key = (p0 - o0, p1 - o1, p2 - o2, dt_s)
        motors = self._motor_cache.get(key)   # :meth:`_motor_constants`' cache, looked up here
        if motors is None:
            motors = self._motor_constants(*key)
        (tp0, ka0, dk0, de0, jl0, dt0, ov0), (tp1, ka1, dk1, de1, jl1, dt1, ov1), \
            (tp2, ka2, dk2, de2, jl2, dt2, ov2) = motors
        coul = self._coulomb * dt_s
        # motors: the implicit spring step, saturated at the pull-out torque
        lag = p0 - n0 - q[0] * steps
        w0 = (w[0] + dk0 * lag) / de0
        t = ka0 * (lag - steps * w0 * dt_s)
        j0 = j
        if t > tp0:
            w0 = (w[0] + dt0) / ov0
        elif t < -tp0:
            w0 = (w[0] - dt0) / ov0
        else:
            j0 = jl0
        lag = p1 - n1 - q[1] * steps
        w1 = (w[1] + dk1 * lag) / de1
        t = ka1 * (lag - steps * w1 * dt_s)
        j1 = j
        if t > tp1:
            w1 = (w[1] + dt1) / ov1
        elif t < -tp1:
            w1 = (w[1] - dt1) / ov1
        else:
            j1 = jl1
        lag = p2 - n2 - q[2] * steps
        w2 = (w[2] + dk2 * lag) / de2
        t = ka2 * (lag - steps * w2 * dt_s)
        j2 = j
        if t > tp2:
            w2 = (w[2] + dt2) / ov2
        elif t < -tp2:
            w2 = (w[2] - dt2) / ov2
        else:
            j2 = jl2
        # gearbox Coulomb friction
        dw = coul / j0
        w0 = w0 - dw if w0 > dw else (w0 + dw if w0 < -dw else 0.0)
        dw = coul / j1
        w1 = w1 - dw if w1 > dw else (w1 + dw if w1 < -dw else 0.0)
        dw = coul / j2
        w2 = w2 - dw if w2 > dw else (w2 + dw if w2 < -dw else 0.0)
        # rollers
        lat = (n0x * vx + n0y * vy + om * kn0) * 1e3
        f0 = rl0 * (1.0 if lat > 1.0 else (-1.0 if lat < -1.0 else lat))
        lat = (n1x * vx + n1y * vy + om * kn1) * 1e3
        f1 = rl1 * (1.0 if lat > 1.0 else (-1.0 if lat < -1.0 else lat))
        lat = (n2x * vx + n2y * vy + om * kn2) * 1e3
        f2 = rl2 * (1.0 if lat > 1.0 else (-1.0 if lat < -1.0 else lat))
        fx = 0.0 + n0x * f0 + n1x * f1 + n2x * f2
        fy = 0.0 + n0y * f0 + n1y * f1 + n2y * f2
        tq = 0.0 + kn0 * f0 + kn1 * f1 + kn2 * f2
        # traction: the impulses that stop every rim slipping, clamped to mu N dt
        dt_m = dt_s / m
        vxs, vys, oms = vx + fx * dt_m, vy + fy * dt_m, om + tq * dt_s / inertia
        s0 = r0 * w0 - (d0x * vxs + d0y * vys + k0 * oms)
        s1 = r1 * w1 - (d1x * vxs + d1y * vys + k1 * oms)
        s2 = r2 * w2 - (d2x * vxs + d2y * vys + k2 * oms)
        j_eff = (j0, j1, j2)
        hit = self._a_inv.get(j_eff)           # :meth:`_traction_inverse`' cache, looked up here
        a_inv, a = hit if hit is not None else self._traction_inverse(j_eff)
        (i00, i01, i02), (i10, i11, i12), (i20, i21, i22) = a_inv
        l0 = i00 * s0 + i01 * s1 + i02 * s2
        l1 = i10 * s0 + i11 * s1 + i12 * s2
        l2 = i20 * s0 + i21 * s1 + i22 * s2
        m0, m1, m2 = mu0 * dt_s, mu1 * dt_s, mu2 * dt_s
        if abs(l0) > m0 or abs(l1) > m1 or abs(l2) > m2:
            l0, l1, l2 = clamped_impulses((s0, s1, s2), (m0, m1, m2), (l0, l1, l2), a)
        fx = fx + d0x * l0 / dt_s + d1x * l1 / dt_s + d2x * l2 / dt_s
        fy = fy + d0y * l0 / dt_s + d1y * l1 / dt_s + d2y * l2 / dt_s
        tq = tq + k0 * l0 / dt_s + k1 * l1 / dt_s + k2 * l2 / dt_s
        w0 = w0 - r0 * l0 / j0
        w1 = w1 - r1 * l1 / j1
        w2 = w2 - r2 * l2 / j2
        w[0], w[1], w[2] = w0, w1, w2
        q0, q1, q2 = q[0] + w0 * dt_s, q[1] + w1 * dt_s, q[2] + w2 * dt_s
        q[0], q[1], q[2] = q0, q1, q2
        (a00, a01, a02), (a10, a11, a12), (a20, a21, a22) = a
        slip = self._slip_list
        ds = s0 - (a00 * l0 + a01 * l1 + a02 * l2)
        slip[0] += (ds if ds > 0.0 else -ds) * dt_s
        ds = s1 - (a10 * l0 + a11 * l1 + a12 * l2)
        slip[1] += (ds if ds > 0.0 else -ds) * dt_s
        ds = s2 - (a20 * l0 + a21 * l1 + a22 * l2)
        slip[2] += (ds if ds > 0.0 else -ds) * dt_s
        # pole slips
        lost = self._lost_list
        lag = p0 - n0 - q0 * steps
        if lag > 2.0:
            lost[0] += 4 * math.ceil((lag - 2.0) / 4.0)
        elif lag < -2.0:
            lost[0] -= 4 * math.ceil((-lag - 2.0) / 4.0)
        lag = p1 - n1 - q1 * steps
        if lag > 2.0:
            lost[1] += 4 * math.ceil((lag - 2.0) / 4.0)
        elif lag < -2.0:
            lost[1] -= 4 * math.ceil((-lag - 2.0) / 4.0)
        lag = p2 - n2 - q2 * steps
        if lag > 2.0:
            lost[2] += 4 * math.ceil((lag - 2.0) / 4.0)
        elif lag < -2.0:
            lost[2] -= 4 * math.ceil((-lag - 2.0) / 4.0)
        self._cmd_list = cmd_new
        self._pos_cmd = pos_new
        self._acc_robot = (fx / m, fy / m)
        return c * fx - s * fy, s * fx + c * fy, tq

    def _forces_general(self, th, vwx, vwy, om, px, py, cmd_new, pos_new, dt_s):
        """The substep's motors, rollers and traction; the world force and torque on the body.

        See :mod:`ceilnav.sim.physics` for the model (steps 1-3).
        """
        c, s = math.cos(th), math.sin(th)
        vx, vy = c * vwx + s * vwy, -s * vwx + c * vwy
        m, inertia, j, steps = self._mass, self._inertia, self._j, self._s
        if self._com_height > 0.0:
            h = self._com_height
            ax, ay = self._acc_robot
            b0 = m * G_M_S2
            b1 = m * (G_M_S2 * self._com[0] - h * ax)
            b2 = m * (G_M_S2 * self._com[1] - h * ay)
            loads = [max(0.0, r[0] * b0 + r[1] * b1 + r[2] * b2) for r in self._load_matrix_inv]
        else:
            loads = self._static_list
        self._loads = loads
        if self._has_zones:
            surfs = [self.floor.surface_at(px + c * x - s * y, py + s * x + c * y).coefficients
                     for x, y in self._pos_list]
        else:
            surfs = self._base3
        pos_old = self._pos_cmd
        lost = self._lost_list
        q, wv = self._q_list, self._w_list
        powered = self._powered
        motors = self._motor_constants(pos_new[0] - pos_old[0], pos_new[1] - pos_old[1],
                                       pos_new[2] - pos_old[2], dt_s)
        coul = self._coulomb * dt_s
        wc = self._wheel_consts
        wstar = [0.0, 0.0, 0.0]
        jeff = [j, j, j]
        ground = [(0.0, 0.0)] * 3
        fx = fy = tq = 0.0
        for i in range(3):
            w0 = wv[i]
            if powered:
                t_po, k1, dtj_k1, denom, j_lin, dtj_tpo, one_visc = motors[i]
                lag = pos_new[i] - lost[i] - q[i] * steps
                w1 = (w0 + dtj_k1 * lag) / denom
                torque = k1 * (lag - steps * w1 * dt_s)
                if torque > t_po:
                    w1 = (w0 + dtj_tpo) / one_visc
                elif torque < -t_po:
                    w1 = (w0 - dtj_tpo) / one_visc
                else:
                    jeff[i] = j_lin
            else:
                w1 = w0 / motors
            dw = coul / jeff[i]
            if w1 > dw:
                w1 -= dw
            elif w1 < -dw:
                w1 += dw
            else:
                w1 = 0.0
            wstar[i] = w1
            mu, roller_mu, drift, drift_dir = surfs[i]
            if drift > 0.0:
                # the pile carries the contact along drift_dir: the ground moves under the wheel
                g = drift * abs(wc[i][8] * w1)
                gx, gy = g * math.cos(drift_dir - th), g * math.sin(drift_dir - th)
                ground[i] = (gx, gy)
            else:
                gx = gy = 0.0
            if roller_mu > 0.0:
                dx, dy, nx, ny, k, kn, rx, ry, rad = wc[i]
                lat = (nx * (vx - gx) + ny * (vy - gy) + om * kn) * 1e3
                lat = 1.0 if lat > 1.0 else (-1.0 if lat < -1.0 else lat)
                f_lat = -roller_mu * loads[i] * lat
                fx += nx * f_lat
                fy += ny * f_lat
                tq += kn * f_lat
        dt_m = dt_s / m
        vxs, vys, oms = vx + fx * dt_m, vy + fy * dt_m, om + tq * dt_s / inertia
        sigma = [0.0, 0.0, 0.0]
        for i in range(3):
            ci = wc[i]
            gx, gy = ground[i]
            sigma[i] = ci[8] * wstar[i] - (ci[0] * (vxs - gx) + ci[1] * (vys - gy) + ci[4] * oms)
        s0, s1, s2 = sigma
        a_inv, a = self._traction_inverse((jeff[0], jeff[1], jeff[2]))
        l0 = a_inv[0][0] * s0 + a_inv[0][1] * s1 + a_inv[0][2] * s2
        l1 = a_inv[1][0] * s0 + a_inv[1][1] * s1 + a_inv[1][2] * s2
        l2 = a_inv[2][0] * s0 + a_inv[2][1] * s1 + a_inv[2][2] * s2
        m0, m1, m2 = surfs[0][0] * loads[0] * dt_s, surfs[1][0] * loads[1] * dt_s, \
            surfs[2][0] * loads[2] * dt_s
        if abs(l0) > m0 or abs(l1) > m1 or abs(l2) > m2:
            l0, l1, l2 = clamped_impulses(sigma, (m0, m1, m2), (l0, l1, l2), a)
        lam = (l0, l1, l2)
        slip = self._slip_list
        for i in range(3):
            dx, dy, nx, ny, k, kn, rx, ry, rad = wc[i]
            li = lam[i]
            fx += dx * li / dt_s
            fy += dy * li / dt_s
            tq += k * li / dt_s
            w = wstar[i] - rad * li / jeff[i]
            wv[i] = w
            qi = q[i] + w * dt_s
            q[i] = qi
            ai = a[i]
            ds = sigma[i] - (ai[0] * l0 + ai[1] * l1 + ai[2] * l2)
            slip[i] += (ds if ds > 0.0 else -ds) * dt_s
            if powered:
                lag = pos_new[i] - lost[i] - qi * steps
                if lag > 2.0:
                    lost[i] += 4 * math.ceil((lag - 2.0) / 4.0)
                elif lag < -2.0:
                    lost[i] -= 4 * math.ceil((-lag - 2.0) / 4.0)
        if not powered:
            for i in range(3):                      # a free rotor holds no position
                lost[i] = round(pos_new[i]) - round(q[i] * steps)
        self._cmd_list = cmd_new
        self._pos_cmd = pos_new
        self._acc_robot = (fx / m, fy / m)
        return c * fx - s * fy, s * fx + c * fy, tq

    def _motor_constants(self, d0: float, d1: float, d2: float, dt_s: float):
        """Per wheel, the motor's constants for these commanded increments over ``dt_s``.

        ``(T_po, k1, dt k1 / J, the implicit step's denominator, J_eff, dt T_po / J,
        1 + dt c_v / J)`` with the stiffness per step of lag k1 = T_po pi / 2 and the
        pull-out torque T_po at the commanded step rate; unpowered motors: the viscous
        divisor ``1 + dt c_v / J``. Cached: a rate segment asks for the same ones at
        every full substep.
        """
        key = (d0, d1, d2, dt_s)
        hit = self._motor_cache.get(key)
        if hit is not None:
            return hit
        j = self._j
        visc_j = dt_s * self._visc / j
        if not self._powered:
            hit = 1.0 + visc_j
        else:
            k_steps_dt2 = dt_s * dt_s * self._s
            dt_j = dt_s / j
            hit = []
            for d in (d0, d1, d2):
                rate = d / dt_s * self._inv_corner_hz
                t_po = self._t_hold_wheel / math.sqrt(1.0 + rate * rate)
                k1 = t_po * HALF_PI                       # N m per step of lag
                hit.append((t_po, k1, dt_j * k1, 1.0 + k_steps_dt2 * k1 / j + visc_j,
                            j + k_steps_dt2 * k1, dt_j * t_po, 1.0 + visc_j))
        if len(self._motor_cache) > 1024:
            self._motor_cache.clear()
        self._motor_cache[key] = hit
        return hit

    def _traction_inverse(self, j_eff: tuple[float, float, float]):
        """A^-1 and A of the slip equations ``sigma_after = sigma - A lam`` for these inertias."""
        hit = self._a_inv.get(j_eff)
        if hit is None:
            # A = B + diag(R^2 / J), B the body's part (constant); inverted by cofactors in
            # plain floats: the wheel inertias change with the commanded rate every frame
            if self._b_list is None:
                self._b_list = self.model.traction_matrix((math.inf,) * 3).tolist()
            a = [row[:] for row in self._b_list]
            for i in range(3):
                a[i][i] += self._radius_list[i] ** 2 / j_eff[i]
            if len(self._a_inv) > 1024:
                self._a_inv.clear()
            hit = self._a_inv[j_eff] = (_inverse3(a), a)
        return hit


def _inverse3(a: list[list[float]]) -> list[list[float]]:
    """The inverse of a 3 x 3 matrix (lists of floats) by cofactors."""
    (a00, a01, a02), (a10, a11, a12), (a20, a21, a22) = a
    c00, c01, c02 = a11 * a22 - a12 * a21, a12 * a20 - a10 * a22, a10 * a21 - a11 * a20
    d = a00 * c00 + a01 * c01 + a02 * c02
    return [[c00 / d, (a02 * a21 - a01 * a22) / d, (a01 * a12 - a02 * a11) / d],
            [c01 / d, (a00 * a22 - a02 * a20) / d, (a02 * a10 - a00 * a12) / d],
            [c02 / d, (a01 * a20 - a00 * a21) / d, (a00 * a11 - a01 * a10) / d]]
