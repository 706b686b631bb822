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

Steps 1-3 are :class:`ceilnav.sim.substep.OmniSubstep`'s (plain floats, no
pymunk); :class:`OmniBody` adds step 4. Per substep the body's state is read
and its force and torque are set once, through the Chipmunk functions that
pymunk's own properties call (without building a ``Vec2d`` for each), which
with the unrolled common case halves the cost of a substep (about 5 us).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
import pymunk

from ..motors import MotionProfile
from ..robot import RobotParams
from .drive import DriveSegment, SteppedSimulator
from .floor import SURFACES, Floor, FloorZone, Surface
from .physics_params import G_M_S2, BodyParams, DriveParams
from .substep import OmniSubstep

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

_SET_FORCE, _SET_TORQUE = pymunk.Body.force.fset, pymunk.Body.torque.fset
try:  # Chipmunk's accessors, as pymunk's own properties call them (without their Vec2d wrapping)
    from pymunk._chipmunk_cffi import lib as _CP

    _GET_ANGLE, _GET_VEL, _GET_ANGVEL, _GET_POS = (
        _CP.cpBodyGetAngle, _CP.cpBodyGetVelocity, _CP.cpBodyGetAngularVelocity,
        _CP.cpBodyGetPosition)
    _SET_FORCE_CP, _SET_TORQUE_CP, _SPACE_STEP = (
        _CP.cpBodySetForce, _CP.cpBodySetTorque, _CP.cpSpaceStep)
except (ImportError, AttributeError):  # pragma: no cover - another pymunk layout
    _CP = None
#: Smallest substep rate the sandbox accepts (the rotor/traction model needs it).
MIN_SUBSTEP_HZ = 500.0


class OmniBody(OmniSubstep):
    """The robot's body, wheels and motors, integrated at a fixed substep.

    The wheels, motors and contacts (:class:`ceilnav.sim.substep.OmniSubstep`)
    in plain floats, the body a pymunk rigid body.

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
        super().__init__(params, pose_world, body=body, drive=drive, floor=floor,
                         initial_steps=initial_steps)
        pose, com = self._start_pose, self._com
        self.time_s = 0.0
        self.space = pymunk.Space()
        self.body = pymunk.Body(self._mass, self._inertia)
        self.body.center_of_gravity = (float(com[0]), float(com[1]))
        self.body.angle = float(pose[2])         # before the position: pymunk turns about the COM
        self.body.position = (float(pose[0]), float(pose[1]))
        self.space.add(self.body)
        self.space.step(0.0)                     # pymunk's own checks of the body, once
        # the raw Chipmunk handles of body and space (None: pymunk's public properties)
        self._cb = None if _CP is None else self.body._body
        self._cs = None if _CP is None else self.space._space

    @property
    def pose_world(self) -> np.ndarray:
        """(x_m, y_m, theta_rad) of the robot frame origin."""
        p = self.body.position
        return np.array([p.x, p.y, self.body.angle])

    def angle_rad(self) -> float:
        """The body's (unwrapped) heading, read without building a pymunk ``Vec2d``."""
        cb = self._cb
        return float(self.body.angle) if cb is None else _GET_ANGLE(cb)

    def pose_tuple(self) -> tuple[float, float, float]:
        """:attr:`pose_world` as a tuple of floats, read through Chipmunk's accessors."""
        cb = self._cb
        if cb is None:
            b = self.body
            p = b.position
            return (float(p.x), float(p.y), float(b.angle))
        p = _GET_POS(cb)
        return (p.x, p.y, _GET_ANGLE(cb))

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
        is a pole slip (4 steps lost). The body's state is read and its force
        and torque set once per substep, through Chipmunk's own accessors (the
        functions pymunk's properties call) where pymunk exposes them.
        """
        cmd_new, pos_new = self.commands(commanded_steps, command_steps)
        self._advance(cmd_new, pos_new, dt_s)

    def _advance(self, cmd_new: list, pos_new: list, dt_s: float) -> None:
        """:meth:`step` with the commands already lists (int pulses, float progress)."""
        cb = self._cb
        if cb is not None:
            vel = _GET_VEL(cb)
            if self._has_zones:
                p = _GET_POS(cb)
                px, py = p.x, p.y
            else:
                px = py = 0.0
            fx, fy, tq = self.forces(_GET_ANGLE(cb), vel.x, vel.y, _GET_ANGVEL(cb), px, py,
                                     cmd_new, pos_new, dt_s)
            _SET_FORCE_CP(cb, (fx, fy))
            _SET_TORQUE_CP(cb, tq)
            _SPACE_STEP(self._cs, dt_s)
        else:
            b = self.body
            (vx, vy), (px, py) = b.velocity, b.position
            fx, fy, tq = self.forces(b.angle, vx, vy, b.angular_velocity, px, py,
                                     cmd_new, pos_new, dt_s)
            _SET_FORCE(b, (fx, fy))   # the property setters, without pymunk's
            _SET_TORQUE(b, tq)        # attribute-name check
            self.space.step(dt_s)
        self.time_s += dt_s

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
        return self._omni.pose_tuple()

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
        self._substeps(segment, local_cycle, ())

    def _substeps(self, segment: DriveSegment, local_cycle: int, marks) -> list[float]:
        """:meth:`_advance_body`, and the body's heading at each of ``marks`` on the way.

        ``marks``: increasing local cycles after the body's, each a point of
        the substep grid or ``local_cycle`` (where a substep ends anyway).
        """
        f_in = self._drive.f_in_hz
        ticks = self._ticks
        start = segment.start_cycle
        a0, a1, a2 = segment.start_steps
        t0, t1, t2 = segment.total_steps
        n = segment.cycles
        progress = segment.progress
        omni = self._omni
        cmd = omni._cmd_list          # the dynamics follow the progress, not the whole pulses
        # OmniBody._advance, inlined below for the common case (Chipmunk's accessors, no zones)
        cb, cs, forces = omni._cb, omni._cs, omni.forces
        inline = cb is not None and not omni._has_zones
        local = self._local
        angles: list[float] = []
        n_marks, k = len(marks), 0
        mark = marks[0] if n_marks else -1
        t_s = omni.time_s
        while local < local_cycle:
            end_local = ((start + local) // ticks + 1) * ticks - start
            if end_local > local_cycle:
                end_local = local_cycle
            u = progress(end_local) if end_local < n else 1.0
            pos = [a0 + u * t0, a1 + u * t1, a2 + u * t2]
            dt_s = (end_local - local) / f_in
            if inline:
                vel = _GET_VEL(cb)
                fx, fy, tq = forces(_GET_ANGLE(cb), vel.x, vel.y, _GET_ANGVEL(cb), 0.0, 0.0,
                                    cmd, pos, dt_s)
                _SET_FORCE_CP(cb, (fx, fy))
                _SET_TORQUE_CP(cb, tq)
                _SPACE_STEP(cs, dt_s)
                t_s += dt_s
            else:
                omni._advance(cmd, pos, dt_s)
                t_s = omni.time_s
            local = end_local
            if local == mark:
                angles.append(_GET_ANGLE(cb) if inline else omni.angle_rad())
                k += 1
                mark = marks[k] if k < n_marks else -1
        omni.time_s = t_s
        if local == n:
            omni._cmd_list, omni._count_source = [a0 + t0, a1 + t1, a2 + t2], None
        elif local == local_cycle:    # the whole-pulse count here, worked out if it is read
            omni._count_source = functools.partial(_count_after, segment, local)
        self._local = local
        if k != n_marks:
            raise RuntimeError(f"substep marks {marks!r} are not on the grid up to {local_cycle}")
        return angles

    def _sample_gyro(self, segment: DriveSegment, upto_cycle: int) -> None:
        """Sample the gyro up to ``upto_cycle`` without cutting the substep grid.

        The body advances on its fixed grid to the grid point at or after each
        sample instant (never past ``upto_cycle``, which is a cut anyway), in
        one pass, noting its heading there; the heading at a sample instant is
        interpolated linearly between the body's headings where it stopped
        before and after the instant. Within those ~10 ms the heading is
        smooth and the interpolation's error is far under the gyro's noise;
        at the frames, where every reading is summed, it is exact. Cutting the
        grid at every 100 Hz sample instead would add a fifth more substeps and
        make the integration step depend on the sensor.
        """
        g = self._gyro
        if g is None:
            return
        cycles = g.cycles_until(upto_cycle)
        if not cycles:
            return
        start, ticks = segment.start_cycle, self._ticks
        end_local = upto_cycle - start
        here = self._local
        stops = []                    # where the body stops: the grid point after a sample
        for c in cycles:
            if c - start > here:
                here = min(-(-c // ticks) * ticks - start, end_local)
                stops.append(here)
        c1, th1 = self._local, self._omni.angle_rad()
        angles = self._substeps(segment, stops[-1], stops) if stops else []
        c0 = th0 = None               # the body's stop before c1, in this call
        headings = []
        k = 0
        for c in cycles:
            c_local = c - start
            if c_local > c1:
                c0, th0 = c1, th1
                c1, th1 = stops[k], angles[k]
                k += 1
            if c_local == c1 or c0 is None:
                headings.append(th1)
            else:                     # c0 <= c_local < c1: between the two
                headings.append(th0 + (th1 - th0) * (c_local - c0) / (c1 - c0))
        g.sample_many(cycles, headings)


def _count_after(segment: DriveSegment, local_cycle: int) -> list[int]:
    """Cumulative whole pulses ``local_cycle`` cycles into ``segment``."""
    a0, a1, a2 = segment.start_steps
    done = segment.steps_after(local_cycle)
    return [int(a0 + done[0]), int(a1 + done[1]), int(a2 + done[2])]
