"""The omni-wheel robot as a rigid body in pymunk: wheel slip, roller resistance, lost steps.

Model (one top-down pymunk body, no gravity; everything else in plain floats)
--------------------------------------------------------------------------------
Each substep of fixed length ``dt`` (>= 500 Hz) does, in this order:

1. **Motors.** Wheel i has angle q_i and rate w_i (wheel side of the 246:1 gear) and
   a commanded angle c_i (the drive's smooth pulse progress / steps per wheel radian).
   The motor is a synchronous (stepper-like) drive resolved at the substep: the
   rotor follows the command as a spring of the two-phase stepper's stiffness at
   zero lag (``T = T_po(f) sin(pi e / 2)`` for a lag of e steps, linearised),
   its torque capped at the pull-out torque ``T_po`` that falls with the commanded
   step rate f (:meth:`DriveParams.pull_out_torque_n_m`). A lag past 2 steps is a
   pole slip: 4 steps lost. Reflected inertia J = J_rotor G^2 + J_wheel; the motor
   and the gearbox friction (Coulomb + viscous) are integrated implicitly
   (linearised backward Euler), so the stiff drive is stable at any substep rate.
2. **Traction.** The rim speed R w_i minus the contact point's speed along the
   wheel's drive direction is the slip. The traction impulses that would make all
   three slips zero at the end of the substep solve one 3 x 3 system (body mass,
   inertia about the centre of mass, the wheels' effective inertia); each is clamped
   to ``mu N_i dt`` (Coulomb), so a wheel asked for more slips.
   This is the pymunk tank example's idea (a velocity constraint with a
   ``max_force``) written for three directional contacts.
3. **Rollers.** Across the drive direction the rollers roll freely against a
   small Coulomb resistance ``roller_mu N_i``, regularised below 1 mm/s.
   A carpet's pile carries each contact along the pile direction at ``drift``
   times the wheel's rim speed, as if the ground moved under the wheel (the
   observed "carpet drift" of wheeled robots: a few per cent of the distance
   rolled, sideways, whatever the traction); slip and roller speeds are taken
   relative to that moving ground.
4. **Body.** The sum of contact forces and their moment about the centre of mass
   are given to the pymunk body, and ``space.step(dt)`` integrates it.

Normal loads: the static distribution over the three contacts that puts the
centre of mass (chassis + payload) where it is; with ``com_height_m > 0`` the
previous substep's acceleration shifts load (load transfer).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pymunk

from ..motors import MotionProfile
from ..robot import RobotParams
from .drive import DriveSegment, SteppedSimulator
from .floor import SURFACES, Floor, FloorZone, Surface
from .physics_params import G_M_S2, BodyParams, DriveParams, clamped_impulses, contact_model

__all__ = [
    "PhysicsSimulator",
    "OmniBody",
    "PhysicsLog",
    "BodyParams",
    "DriveParams",
    "Floor",
    "FloorZone",
    "Surface",
    "SURFACES",
    "G_M_S2",
]

HALF_PI = math.pi / 2

_SET_FORCE, _SET_TORQUE = pymunk.Body.force.fset, pymunk.Body.torque.fset
#: Smallest substep rate the sandbox accepts (the rotor/traction model needs it).
MIN_SUBSTEP_HZ = 500.0


class OmniBody:
    """The robot's body, wheels and motors, integrated at a fixed substep.

    Parameters
    ----------
    params : RobotParams
        Geometry and drive train (wheel radius R, body radius W, gear, steps).
    pose_world : array_like, (3,)
        Start pose (x_m, y_m, theta_rad) of the robot frame (eq. 1).
    body, drive, floor : BodyParams, DriveParams, Floor
        Mass properties and imperfections; motors; floor surfaces.
    initial_steps : array_like of int, (3,)
        Commanded step counts at the start (the rotors sit there).

    Notes
    -----
    Call :meth:`step` with the cumulative commanded steps at the END of each
    substep (whole steps, as the seam's stepper drive emits them).
    """

    def __init__(self, params: RobotParams, pose_world, *, body: BodyParams | None = None,
                 drive: DriveParams | None = None, floor: Floor | None = None,
                 initial_steps=(0, 0, 0)) -> None:
        self.params = params
        self.body_params = body = body or BodyParams()
        self.drive = drive = drive or DriveParams()
        self.floor = floor = floor or Floor()
        pose = np.asarray(pose_world, dtype=float)
        if pose.shape != (3,) or not np.all(np.isfinite(pose)):
            raise ValueError("pose_world must be three finite numbers (x_m, y_m, theta_rad), "
                             f"got {pose_world!r}")
        model = self.model = contact_model(params, body)
        pos, dirs, com = model.positions, model.directions, model.com_robot
        m, inertia = model.mass_kg, model.inertia_kg_m2
        loads = model.static_loads_n
        self._load_matrix_inv = model.load_matrix_inv
        self._radius = model.radius_m
        self._com = com
        self._pos = pos
        self._dirs = dirs
        self._normals = model.normals
        self._k = model.k
        self._kn = model.kn
        self._mass, self._inertia = m, inertia
        self._j = drive.wheel_inertia_total_kg_m2(params)
        self._s = params.steps_per_wheel_rad
        self._cmd_list = [int(x) for x in np.asarray(initial_steps, dtype=np.int64)]
        self._pos_cmd = [float(x) for x in self._cmd_list]
        self._q_list = [x / self._s for x in self._cmd_list]               # wheel angles
        self._w_list = [0.0, 0.0, 0.0]
        self._lost_list = [0, 0, 0]
        self._slip_list = [0.0, 0.0, 0.0]
        self._acc_robot = (0.0, 0.0)
        self._static_list = [float(x) for x in loads]
        self._loads = list(self._static_list)
        self._pos_list = [tuple(map(float, r)) for r in pos]
        self._load_matrix_inv = self._load_matrix_inv.tolist()
        self._a_inv = {}
        self._b_list = None
        self._radius_list = [float(r) for r in self._radius]
        self._setup_fast()
        self.time_s = 0.0
        self.space = pymunk.Space()
        self.body = pymunk.Body(m, inertia)
        self.body.center_of_gravity = (float(com[0]), float(com[1]))
        self.body.angle = float(pose[2])         # before the position: pymunk turns about the COM
        self.body.position = (float(pose[0]), float(pose[1]))
        self.space.add(self.body)

    # -- state --------------------------------------------------------------------
    @property
    def pose_world(self) -> np.ndarray:
        """(x_m, y_m, theta_rad) of the robot frame origin."""
        p = self.body.position
        return np.array([p.x, p.y, self.body.angle])

    @property
    def velocity_robot(self) -> np.ndarray:
        """(xdot_r, ydot_r, thetadot) of the robot frame origin, in the robot frame (eq. 5)."""
        th = self.body.angle
        c, s = math.cos(th), math.sin(th)
        om = self.body.angular_velocity
        v = self.body.velocity
        vx, vy = c * v.x + s * v.y, -s * v.x + c * v.y               # COM velocity, robot frame
        # origin = COM - c:  v_o = v_com + omega x (-c)
        return np.array([vx + om * self._com[1], vy - om * self._com[0], om])

    @property
    def wheel_angle_rad(self) -> np.ndarray:
        """What each wheel has turned (the encoders' truth), radians."""
        return np.array(self._q_list)

    @property
    def wheel_rate_rad_s(self) -> np.ndarray:
        """Wheel rates, rad/s."""
        return np.array(self._w_list)

    @property
    def commanded_steps(self) -> np.ndarray:
        """Every pulse sent so far, per motor."""
        return np.array(self._cmd_list, dtype=np.int64)

    @property
    def lag_steps(self) -> np.ndarray:
        """Commanded minus actual wheel angle, in motor steps (lost steps included)."""
        return np.array(self._cmd_list) - np.array(self._q_list) * self._s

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

    # -- integration ----------------------------------------------------------------
    def _setup_fast(self) -> None:
        """Plain-float copies of the constants the substep uses (numpy is slow on 3-vectors)."""
        r = self._pos - self._com
        self._wheel_consts = [
            (float(self._dirs[i, 0]), float(self._dirs[i, 1]), float(self._normals[i, 0]),
             float(self._normals[i, 1]), float(self._k[i]), float(self._kn[i]),
             float(r[i, 0]), float(r[i, 1]), float(self._radius[i])) for i in range(3)]
        d = self.drive
        self._powered = bool(d.powered)
        self._visc = d.gearbox_viscous_n_m_s
        self._coulomb = d.gearbox_coulomb_n_m
        self._t_hold_wheel = d.gear_efficiency * self.params.gear_ratio * d.holding_torque_n_m
        self._inv_corner_hz = 1.0 / d.corner_rate_hz
        self._com_height = self.body_params.com_height_m
        self._has_zones = bool(self.floor.zones)
        self._base3 = (self.floor.base.coefficients,) * 3

    def step(self, commanded_steps, dt_s: float, command_steps=None) -> None:
        """Advance one substep of ``dt_s`` seconds.

        Parameters
        ----------
        commanded_steps : array_like of int, (3,), or None
            Every pulse sent so far, per motor, at the end of the substep; None
            keeps the last count (the simulator passes the count only at frames
            and segment ends, where it is read: the dynamics use ``command_steps``).
        dt_s : float
            Substep length.
        command_steps : array_like of float, (3,), optional
            Where the drive is asked to be at the end of the substep, in
            steps: the smooth progress of the pulse train (which the whole
            pulse count follows to within one step). The count itself
            advances 15 or 16 steps per 31-cycle substep at f_max; following
            it would jerk the rotor by one step in sixteen, a sampling
            artefact (the rotor filters the pulse train at its own resonance).
            Default: ``commanded_steps``.

        Notes
        -----
        The rotor is resolved at the substep, not at each step: within a substep
        it follows the command as a stiff spring (the sinusoid's stiffness at zero
        lag) whose torque saturates at the pull-out torque; a lag beyond 2 steps
        is a pole slip (4 steps lost).
        """
        body = self.body
        th = body.angle
        c, s = math.cos(th), math.sin(th)
        vwx, vwy = body.velocity
        om = body.angular_velocity
        vx, vy = c * vwx + s * vwy, -s * vwx + c * vwy
        m, inertia, j, steps = self._mass, self._inertia, self._j, self._s
        if self._com_height > 0.0:
            h = self._com_height
            ax, ay = self._acc_robot
            li = self._load_matrix_inv
            b0 = m * G_M_S2
            b1 = m * (G_M_S2 * self._com[0] - h * ax)
            b2 = m * (G_M_S2 * self._com[1] - h * ay)
            loads = [max(0.0, r[0] * b0 + r[1] * b1 + r[2] * b2) for r in li]
        else:
            loads = self._static_list
        self._loads = loads
        if self._has_zones:
            px, py = body.position
            surfs = [self.floor.surface_at(px + c * x - s * y, py + s * x + c * y).coefficients
                     for x, y in self._pos_list]
        else:
            surfs = self._base3
        cmd_new = (self._cmd_list if commanded_steps is None
                   else [int(x) for x in commanded_steps])
        pos_new = cmd_new if command_steps is None else [float(x) for x in command_steps]
        pos_old = self._pos_cmd
        lost = self._lost_list
        q, wv = self._q_list, self._w_list
        powered = self._powered
        visc_j = dt_s * self._visc / j
        coul = self._coulomb * dt_s
        k_steps_dt2 = dt_s * dt_s * steps
        t_hold, inv_fc = self._t_hold_wheel, self._inv_corner_hz
        dt_j = dt_s / j
        wc = self._wheel_consts
        wstar = [0.0, 0.0, 0.0]
        jeff = [j, j, j]
        sigma = [0.0, 0.0, 0.0]
        ground = [(0.0, 0.0)] * 3
        fx = fy = tq = 0.0
        for i in range(3):
            w0 = wv[i]
            if powered:
                rate = (pos_new[i] - pos_old[i]) / dt_s * inv_fc
                t_po = t_hold / math.sqrt(1.0 + rate * rate)
                k1 = t_po * HALF_PI                       # N m per step of lag
                lag = pos_new[i] - lost[i] - q[i] * steps
                w1 = (w0 + dt_j * k1 * lag) / (1.0 + k_steps_dt2 * k1 / j + visc_j)
                torque = k1 * (lag - steps * w1 * dt_s)
                if torque > t_po:
                    w1 = (w0 + dt_j * t_po) / (1.0 + visc_j)
                elif torque < -t_po:
                    w1 = (w0 - dt_j * t_po) / (1.0 + visc_j)
                else:
                    jeff[i] = j + k_steps_dt2 * k1
            else:
                w1 = w0 / (1.0 + visc_j)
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
        _SET_FORCE(body, (c * fx - s * fy, s * fx + c * fy))   # the property setters, without
        _SET_TORQUE(body, tq)                                   # pymunk's attribute-name check
        self.space.step(dt_s)
        self.time_s += dt_s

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
            if len(self._a_inv) > 64:
                self._a_inv.clear()
            hit = self._a_inv[j_eff] = (_inverse3(a), a)
        return hit

    def push(self, impulse_world, point_robot=(0.0, 0.0)) -> None:
        """Give the body an impulse (N s, world frame) at a robot-frame point (tests, studies)."""
        th = self.body.angle
        c, s = math.cos(th), math.sin(th)
        x, y = point_robot
        self.body.apply_impulse_at_world_point(
            tuple(map(float, impulse_world)),
            (self.body.position.x + c * x - s * y, self.body.position.y + s * x + c * y))


@dataclass(frozen=True)
class PhysicsLog:
    """What the sandbox adds to the truth log, one row per :class:`ceilnav.sim.SimLog` row.

    Attributes
    ----------
    time_s : numpy.ndarray, (n,)
    slip_m : numpy.ndarray, (n, 3)
        Cumulative rim travel that did not become motion, per wheel.
    lost_steps : numpy.ndarray of int64, (n, 3)
        Cumulative lost steps per wheel (signed like the command).
    wheel_angle_rad : numpy.ndarray, (n, 3)
        What each wheel really turned.
    normal_loads_n : numpy.ndarray, (n, 3)
    """

    time_s: np.ndarray
    slip_m: np.ndarray
    lost_steps: np.ndarray
    wheel_angle_rad: np.ndarray
    normal_loads_n: np.ndarray


class PhysicsSimulator(SteppedSimulator):
    """The paper's robot as a pymunk rigid body: wheel slip, roller drag, lost steps.

    Implements :class:`ceilnav.sim.Simulation`, and the class is a
    :class:`ceilnav.sim.SimulatorFactory`: ``run_mission(...,
    simulator=PhysicsSimulator)`` or ``functools.partial(PhysicsSimulator,
    floor=Floor.preset("carpet"))``. The commands, the stepper drive and the
    7 frames/s clock are :class:`ceilnav.sim.SteppedSimulator`'s, shared with
    :class:`ceilnav.sim.KinematicSimulator`; only the body differs.

    Parameters
    ----------
    camera : object with ``capture(pose_world)``, or None
    params : RobotParams, optional
    pose_world : array_like, (3,)
        True start pose.
    rng : numpy.random.Generator, optional
        The run's simulator stream (the body is deterministic and draws
        nothing from it; the sensors draw their noise from it).
    body : BodyParams, optional
        Mass, inertia, payload and imperfections (default: the ideal robot).
    floor : Floor, optional
        Surfaces under the robot (default: tile everywhere).
    drive : DriveParams, optional
        Motors (default: strong enough for the paper's rectangular profile).
    substep_hz : float
        Substep rate, >= 500 Hz. The substep is a whole number of motor-clock
        cycles (``f_in = 2 f_max``), ``floor(f_in / substep_hz)``: 31 cycles =
        508 Hz by default. A substep is cut short where a frame or a command
        change falls, so the body is exactly where it is at every frame.
    profile : MotionProfile, optional
        Default profile of :meth:`move` (the paper's rectangular one).
    encoder_ticks_per_rev : int or None
        With a number, every frame carries ``readings["wheel_ticks"]``: what
        each wheel really turned, in encoder ticks (int64 (3,)).
    sensors : sequence of ceilnav.sim.sensors.Gyro / Compass, optional
        Sensors filling ``Frame.readings``, their noise drawn from ``rng``.

    Notes
    -----
    Truth for scoring: :attr:`pose_world`, :attr:`log`, :attr:`physics_log`,
    :attr:`slip_m`, :attr:`lost_steps`. Guidance sees none of it.
    """

    def __init__(
        self,
        camera,
        params: RobotParams | None = None,
        pose_world=(0.0, 0.0, 0.0),
        rng: np.random.Generator | None = None,
        *,
        body: BodyParams | None = None,
        floor: Floor | None = None,
        drive: DriveParams | None = None,
        substep_hz: float = 508.0,
        profile: MotionProfile | None = None,
        encoder_ticks_per_rev: int | None = None,
        sensors=None,
    ) -> None:
        if rng is not None and not isinstance(rng, np.random.Generator):
            raise ValueError(f"rng must be a numpy.random.Generator or None, got {rng!r}")
        for name, value, cls in (("body", body, BodyParams), ("floor", floor, Floor),
                                 ("drive", drive, DriveParams)):
            if value is not None and not isinstance(value, cls):
                raise ValueError(f"{name} must be a {cls.__name__} or None, got {value!r}")
        super().__init__(camera, params, profile, sensors=sensors, rng=rng)
        f_in = self._drive.f_in_hz
        try:
            hz = float(substep_hz)
        except (TypeError, ValueError):
            raise ValueError(f"substep_hz must be a number in Hz, got {substep_hz!r}") from None
        if not (math.isfinite(hz) and MIN_SUBSTEP_HZ <= hz <= f_in):
            raise ValueError(
                f"substep_hz must be between {MIN_SUBSTEP_HZ:g} Hz and the motor clock "
                f"{f_in:g} Hz, got {substep_hz!r}")
        self._ticks = int(f_in // hz)
        if f_in / self._ticks < MIN_SUBSTEP_HZ:
            self._ticks -= 1
        if encoder_ticks_per_rev is not None:
            if isinstance(encoder_ticks_per_rev, bool) or not isinstance(
                    encoder_ticks_per_rev, (int, np.integer)) or not (
                    1 <= encoder_ticks_per_rev <= 10_000_000):
                raise ValueError("encoder_ticks_per_rev must be an integer in [1, 1e7] or None, "
                                 f"got {encoder_ticks_per_rev!r}")
        self._encoder = encoder_ticks_per_rev
        x, y, th = self._start_pose(pose_world)
        self._omni = OmniBody(self._params, (x, y, th), body=body, drive=drive, floor=floor)
        self._segment: DriveSegment | None = None
        self._local = 0
        self._phys_rows: list[tuple] = []
        self._start_log()

    # -- truth ------------------------------------------------------------------------
    @property
    def substep_hz(self) -> float:
        """The substep rate actually used (a whole number of motor-clock cycles)."""
        return self._drive.f_in_hz / self._ticks

    @property
    def body(self) -> OmniBody:
        """The integrated body (truth; for scoring and studies)."""
        return self._omni

    @property
    def slip_m(self) -> np.ndarray:
        """Rim travel that did not become motion so far, per wheel (m)."""
        return self._omni.slip_m

    @property
    def lost_steps(self) -> np.ndarray:
        """Steps lost so far, per wheel."""
        return self._omni.lost_steps

    @property
    def physics_log(self) -> PhysicsLog:
        """Slip, lost steps, wheel angles and loads at every truth-log row."""
        rows = self._phys_rows
        return PhysicsLog(
            time_s=np.array([r[0] for r in rows], dtype=float) / self._drive.f_in_hz,
            slip_m=np.array([r[1] for r in rows], dtype=float).reshape(-1, 3),
            lost_steps=np.array([r[2] for r in rows], dtype=np.int64).reshape(-1, 3),
            wheel_angle_rad=np.array([r[3] for r in rows], dtype=float).reshape(-1, 3),
            normal_loads_n=np.array([r[4] for r in rows], dtype=float).reshape(-1, 3),
        )

    def push(self, impulse_world, point_robot=(0.0, 0.0)) -> None:
        """Give the robot an impulse (N s, world frame) at a robot-frame point."""
        self._omni.push(impulse_world, point_robot)

    # -- SteppedSimulator hooks ------------------------------------------------------------
    def _body_pose(self) -> tuple[float, float, float]:
        b = self._omni.body
        p = b.position
        return (float(p.x), float(p.y), float(b.angle))

    def _record(self, frame_index: int) -> None:
        super()._record(frame_index)
        o = self._omni
        self._phys_rows.append((self._drive.cycle, tuple(o._slip_list), tuple(o._lost_list),
                                tuple(o._q_list), tuple(o._loads)))

    def _frame_readings(self):
        base = super()._frame_readings()
        if self._encoder is None:
            return base
        ticks = np.floor(self._omni.wheel_angle_rad / (2 * math.pi) * self._encoder)
        return {**base, "wheel_ticks": ticks.astype(np.int64)}

    def _begin_segment(self, segment: DriveSegment) -> None:
        self._segment = segment
        self._local = 0

    def _advance_body(self, segment: DriveSegment, local_cycle: int) -> None:
        """Substeps on the fixed grid of the motor clock up to ``local_cycle`` cycles in."""
        f_in = self._drive.f_in_hz
        ticks = self._ticks
        start = segment.start_cycle
        s0 = segment.start_steps
        tot = segment.total_steps
        n = segment.cycles
        step = self._omni.step
        while self._local < local_cycle:
            g = start + self._local
            end_local = min((g // ticks + 1) * ticks - start, local_cycle)
            u = segment.progress(end_local) if end_local < n else 1.0
            count = None  # the whole-pulse count is only read at a frame or a segment's end
            if end_local == local_cycle:
                done = tot if end_local == n else segment.steps_after(end_local)
                count = (s0[0] + done[0], s0[1] + done[1], s0[2] + done[2])
            step(count, (end_local - self._local) / f_in,
                 (s0[0] + u * tot[0], s0[1] + u * tot[1], s0[2] + u * tot[2]))
            self._local = end_local


def _inverse3(a: list[list[float]]) -> list[list[float]]:
    """The inverse of a 3 x 3 matrix (lists of floats) by cofactors."""
    (a00, a01, a02), (a10, a11, a12), (a20, a21, a22) = a
    c00, c01, c02 = a11 * a22 - a12 * a21, a12 * a20 - a10 * a22, a10 * a21 - a11 * a20
    d = a00 * c00 + a01 * c01 + a02 * c02
    return [[c00 / d, (a02 * a21 - a01 * a22) / d, (a01 * a12 - a02 * a11) / d],
            [c01 / d, (a00 * a22 - a02 * a20) / d, (a02 * a10 - a00 * a12) / d],
            [c02 / d, (a01 * a20 - a00 * a21) / d, (a00 * a11 - a01 * a10) / d]]
