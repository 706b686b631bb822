"""One substep of the sandbox's wheels: motors, rollers, traction -> the force on the body.

:class:`Wheels` holds the three wheels' constants and state (angles, rates,
lost steps, slip, normal loads) of one robot, as Python floats, or of N
robots, as numpy arrays of shape (N,) (one per wheel: the wheel index comes
first). :func:`wheel_forces` advances them by one substep and returns the
force and torque they put on the body over it, from the body's state at the
substep's start. Both integrators call it:
:class:`ceilnav.sim.physics.OmniBody` (a pymunk body, one robot) and
:class:`ceilnav.sim.batch.BatchOmni` (numpy, N robots). The models are
:mod:`ceilnav.sim.motor` (the stepper or the servo drive) and :mod:`ceilnav.sim.contact` (loads,
rollers, traction); :mod:`ceilnav.sim.physics` describes the whole.

References
----------
.. [1] Shih & Ku (2016), eq. (4) (where the wheels sit and drive), section 5.2
   (the motors follow a pulse train).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..motors import input_clock_hz
from ..robot import RobotParams
from .contact import (
    creep_compliance,
    ground_velocity,
    inverse3,
    normal_loads,
    roller_force,
    traction_impulses,
    traction_matrix,
)
from .elementwise import any_true, cos_sin, where
from .motor import (
    ServoDrive,
    Stepper,
    following_error_faults,
    free_rotor_lost_steps,
    free_rotor_step,
    gearbox_friction,
    pole_slips,
    rotor_spring,
    rotor_step,
    servo_step,
)
from .physics_params import ContactModel

__all__ = ["SUBSTEP_CYCLES", "MIN_SUBSTEP_HZ", "Wheels", "wheel_forces", "substep_cycles"]

#: The substep of both integrators, in motor-clock cycles (``f_in = 2 f_max``): the
#: pymunk sandbox's :class:`ceilnav.sim.physics.PhysicsSimulator` and the Monte Carlo's
#: :class:`ceilnav.sim.batch.BatchOmni`. 8 cycles = 1968 Hz for the paper's robot,
#: chosen by :func:`ceilnav.sim.batch.convergence`: there a rectangular start's yaw and
#: sideways offset change by less than :data:`ceilnav.sim.batch.CONVERGENCE_TOLERANCE`
#: (2 %) to a 4x finer substep on
#: tile, wet tile and carpet (``tests/test_substep.py``).
SUBSTEP_CYCLES = 8
#: Smallest substep rate the sandbox accepts (for :func:`ceilnav.sim.batch.convergence`'s
#: coarsest rows; the implicit rotor and traction stay stable there).
MIN_SUBSTEP_HZ = 240.0


def substep_cycles(substep_hz: float, params: RobotParams) -> int:
    """The whole motor-clock cycles of a substep asked for as a rate (at least ``substep_hz``).

    ``floor(f_in / substep_hz)`` cycles, one fewer if that rate falls under
    :data:`MIN_SUBSTEP_HZ`.
    """
    f_in = input_clock_hz(params)
    cycles = int(f_in // substep_hz)
    if f_in / cycles < MIN_SUBSTEP_HZ:
        cycles -= 1
    return cycles


class Wheels:
    """The wheels, motors and contacts of one robot (floats) or N robots (arrays of shape (N,)).

    Per-wheel values are sequences of three (wheel 1, 2, 3); a 3 x 3 matrix is
    three rows of three values. Build with :meth:`of_one` or :meth:`of_many`.

    Attributes
    ----------
    motor : Stepper or ServoDrive
    geometry : list of 3 tuples
        Per wheel ``(dx, dy, nx, ny, k, kn, R)`` (robot frame, about the centre of mass).
    angle_rad, rate_rad_s : list of 3
        Wheel angles and rates (wheel side of the gear).
    lost_steps, slip_m : list of 3
        Steps lost and rim travel that did not become motion of the contact, so far.
    command_steps : list of 3
        Where the drive was asked to be at the end of the last substep.
    loads_n : list of 3
        Normal loads at the last substep.
    acc_robot, acc_prev : (ax, ay)
        The centre of mass's acceleration over the last substep and the one before
        (robot frame).
    drive_fault : list of 3
        Servo drives tripped by their following error (latched; always False for a
        :class:`ceilnav.sim.motor.Stepper`).
    """

    def __init__(self, models: Sequence[ContactModel], com_heights_m: Sequence[float],
                 motor: Stepper | ServoDrive, initial_steps, value) -> None:
        # every constant stacked over the robots first: (N, ...) arrays; ``value`` turns a
        # column of N numbers into what the model computes with (a float or an (N,) array)
        def stacked(name):
            return np.stack([np.asarray(getattr(m, name), dtype=float) for m in models])

        d, n = stacked("directions"), stacked("normals")             # (N, 3, 2)
        k, kn, radius = stacked("k"), stacked("kn"), stacked("radius_m")  # (N, 3)
        com = stacked("com_robot")                                    # (N, 2)
        body = np.stack([m.body_matrix() for m in models])             # (N, 3, 3)
        load_inv, loads = stacked("load_matrix_inv"), stacked("static_loads_n")
        self.motor = motor
        #: per wheel: drive direction (dx, dy), roller direction (nx, ny), their moments
        #: k = r x d and kn = r x n about the centre of mass, and the true radius R
        self.geometry = [(value(d[:, i, 0]), value(d[:, i, 1]), value(n[:, i, 0]),
                          value(n[:, i, 1]), value(k[:, i]), value(kn[:, i]),
                          value(radius[:, i])) for i in range(3)]
        self.radius_m = [g[6] for g in self.geometry]
        self.mass_kg = value(np.array([m.mass_kg for m in models]))
        self.inertia_kg_m2 = value(np.array([m.inertia_kg_m2 for m in models]))
        self.com_robot = (value(com[:, 0]), value(com[:, 1]))
        self.com_height_m = value(np.asarray(com_heights_m, dtype=float))
        self.load_transfer = any(h > 0.0 for h in com_heights_m)
        rows = [[value(body[:, i, j]) for j in range(3)] for i in range(3)]
        if np.array_equal(body, body.transpose(0, 2, 1)):
            # symmetric (B is): the lower triangle holds the upper's values themselves, so
            # that :func:`ceilnav.sim.contact.inverse3` computes each cofactor once
            rows[1][0], rows[2][0], rows[2][1] = rows[0][1], rows[0][2], rows[1][2]
        self.body_matrix = tuple(tuple(row) for row in rows)
        self.load_matrix_inv = tuple(tuple(value(load_inv[:, i, j]) for j in range(3))
                                     for i in range(3))
        self.static_loads_n = [value(loads[:, i]) for i in range(3)]
        steps = np.asarray(initial_steps, dtype=float).reshape(-1, 3)
        self.command_steps = [value(steps[:, i]) for i in range(3)]
        self.angle_rad = [c / motor.steps_per_rad for c in self.command_steps]
        zero = value(np.zeros(len(models)))
        self.rate_rad_s = [zero] * 3
        self.lost_steps = [zero] * 3
        self.slip_m = [zero] * 3
        self.loads_n = list(self.static_loads_n)
        self.acc_robot = (zero, zero)
        self.acc_prev = (zero, zero)
        self.servo = isinstance(motor, ServoDrive)
        self.drive_fault = [zero > 0.0] * 3
        # one robot's springs, remembered (None: N robots, computed)
        single = not isinstance(zero, np.ndarray)
        self._springs: dict | None = {} if single else None

    # One robot's motors see the same commanded increment at every full substep of a
    # command, so the same spring constants: computing them once per command and
    # looking them up after (up to 1024) saves a part of what a substep of the pymunk
    # sandbox costs beyond pymunk. N robots' arrays are computed every substep. (The
    # traction system depends on the loads and the creep's rolling speed, so it is
    # computed every substep.)

    def rotor_springs(self, command_steps, dt_s: float) -> list:
        """The three rotors' :func:`ceilnav.sim.motor.rotor_spring` towards ``command_steps``."""
        last = self.command_steps
        key = (command_steps[0] - last[0], command_steps[1] - last[1],
               command_steps[2] - last[2], dt_s)              # the increments and the substep
        if self._springs is None:
            return [rotor_spring(self.motor, d / dt_s, dt_s) for d in key[:3]]
        hit = self._springs.get(key)
        if hit is None:
            if len(self._springs) >= 1024:
                self._springs.clear()
            hit = self._springs[key] = [rotor_spring(self.motor, d / dt_s, dt_s)
                                        for d in key[:3]]
        return hit

    def traction_system(self, j_eff_kg_m2, compliance) -> tuple:
        """``(A, A^-1)`` of the slip equations for these effective wheel inertias and creep
        compliances (:func:`ceilnav.sim.contact.traction_matrix`).
        """
        a = traction_matrix(self.body_matrix, self.radius_m, j_eff_kg_m2, compliance)
        return a, inverse3(a)

    @classmethod
    def of_one(cls, model: ContactModel, com_height_m: float, motor: Stepper | ServoDrive,
               initial_steps=(0, 0, 0)) -> Wheels:
        """One robot's wheels, every value a Python float."""
        return cls([model], [com_height_m], motor, initial_steps, lambda column: float(column[0]))

    @classmethod
    def of_many(cls, models: Sequence[ContactModel], com_heights_m: Sequence[float],
                motor: Stepper | ServoDrive) -> Wheels:
        """N robots' wheels, every value a numpy array of shape (N,); commands start at 0."""
        return cls(models, com_heights_m, motor, np.zeros((len(models), 3)),
                   lambda column: np.array(column))


def wheel_forces(wheels: Wheels, surfaces, theta_rad, velocity_world, omega_rad_s,
                 command_steps, dt_s: float, *, drifting: bool = True):
    """Advance the wheels one substep; the force (world frame) and torque they put on the body.

    Model steps 1-4 of :mod:`ceilnav.sim.physics`, in this order: the normal
    loads (load transfer from the acceleration extrapolated linearly from the
    last two substeps), the motors
    (:mod:`ceilnav.sim.motor`), the rollers' resistance, the traction impulses
    under creep and Coulomb limits (:mod:`ceilnav.sim.contact`), then the
    wheels' new angles, slip and lost steps.

    Parameters
    ----------
    wheels : Wheels
        Updated in place.
    surfaces : sequence of 3 tuples
        Per wheel ``(mu, roller_mu, drift, drift_direction_rad, slip_stiffness)`` of the
        floor under it (:attr:`ceilnav.sim.floor.Surface.coefficients`).
    theta_rad, velocity_world, omega_rad_s
        The body's angle, centre-of-mass velocity ``(vx, vy)`` (world frame) and
        turn rate at the substep's start.
    command_steps : sequence of 3
        Where the drive is asked to be at the substep's end (the pulse train's
        smooth progress, in steps).
    dt_s : float
        Substep length.
    drifting : bool
        False: no surface under any wheel drifts (skips the ground's motion).

    Returns
    -------
    (fx_n, fy_n, torque_n_m)
        Constant over the substep; the torque is about the centre of mass.
    """
    motor, servo = wheels.motor, wheels.servo
    steps_per_rad, powered = motor.steps_per_rad, motor.powered
    c, s = cos_sin(theta_rad)
    vwx, vwy = velocity_world
    vx, vy = c * vwx + s * vwy, -s * vwx + c * vwy          # robot frame
    if wheels.load_transfer:
        # the acceleration over this substep, extrapolated from the last two (the loads and
        # the acceleration depend on each other; taking the last substep's as it was left a
        # first-order lag, 2.6 % of a servo start's sideways offset at 1968 Hz on tile).
        # An extrapolation overshoots where the acceleration jumps (an abrupt start): where
        # it would lift a wheel (a load of 0), the last substep's acceleration is used, so a
        # wheel lifts only when the acceleration itself asks for it.
        (ax, ay), (px, py) = wheels.acc_robot, wheels.acc_prev
        args = (wheels.load_matrix_inv, wheels.mass_kg, wheels.com_robot, wheels.com_height_m)
        loads = normal_loads(*args, (2.0 * ax - px, 2.0 * ay - py))
        lifted = (loads[0] <= 0.0) | (loads[1] <= 0.0) | (loads[2] <= 0.0)
        if any_true(lifted):
            plain = normal_loads(*args, (ax, ay))
            loads = [where(lifted, p, e) for p, e in zip(plain, loads, strict=True)]
        wheels.loads_n = loads
    loads, angle = wheels.loads_n, wheels.angle_rad
    lost, rate, last_command = wheels.lost_steps, wheels.rate_rad_s, wheels.command_steps
    springs = wheels.rotor_springs(command_steps, dt_s) if powered and not servo else None
    w_free, j_eff, ground, limit, compliance = [], [], [], [], []
    fx = fy = tq = 0.0
    for i, (_, _, nx, ny, _, kn, radius) in enumerate(wheels.geometry):
        # 1. the motor, then the gearbox's Coulomb friction
        if powered:
            lag = command_steps[i] - lost[i] - angle[i] * steps_per_rad
            if servo:                               # the error counter, the commanded rate
                w_c = (command_steps[i] - last_command[i]) / (steps_per_rad * dt_s)
                w, j, _ = servo_step(motor, rate[i], lag, w_c, dt_s, wheels.drive_fault[i])
            else:
                w, j = rotor_step(motor, springs[i], rate[i], lag, dt_s)
        else:
            w, j = free_rotor_step(motor, rate[i], dt_s)
        w = gearbox_friction(motor, w, j, dt_s)
        w_free.append(w)
        j_eff.append(j)
        # 2. the rollers, against the (drifting) ground
        mu, roller_mu, drift, drift_direction, slip_stiffness = surfaces[i]
        limit.append(mu * loads[i] * dt_s)                  # Coulomb: at most mu N dt
        compliance.append(creep_compliance(slip_stiffness, loads[i], radius * w, dt_s))
        if drifting:
            gx, gy = ground_velocity(drift, drift_direction, radius * w, theta_rad)
            ground.append((gx, gy))
            v_lateral = nx * (vx - gx) + ny * (vy - gy) + omega_rad_s * kn
        else:                                       # a ground at rest: nothing to subtract
            v_lateral = nx * vx + ny * vy + omega_rad_s * kn
        f_lat = roller_force(roller_mu, loads[i], v_lateral)
        fx, fy, tq = fx + nx * f_lat, fy + ny * f_lat, tq + kn * f_lat
    # 3. traction: the impulses that stop the rims slipping once the rollers have acted
    dt_m = dt_s / wheels.mass_kg
    vxs, vys = vx + fx * dt_m, vy + fy * dt_m
    oms = omega_rad_s + tq * dt_s / wheels.inertia_kg_m2
    sigma = []
    for i, (dx, dy, _, _, k, _, radius) in enumerate(wheels.geometry):
        if drifting:
            gx, gy = ground[i]
            sigma.append(radius * w_free[i] - (dx * (vxs - gx) + dy * (vys - gy) + k * oms))
        else:
            sigma.append(radius * w_free[i] - (dx * vxs + dy * vys + k * oms))
    a, a_inv = wheels.traction_system(j_eff, compliance)
    lam = traction_impulses(a, a_inv, sigma, limit)
    # the wheels' new state; the impulses' force and torque on the body
    slip = wheels.slip_m
    for i, (dx, dy, _, _, k, _, radius) in enumerate(wheels.geometry):
        li = lam[i]
        fx, fy, tq = fx + dx * li / dt_s, fy + dy * li / dt_s, tq + k * li / dt_s
        w = rate[i] = w_free[i] - radius * li / j_eff[i]
        q = angle[i] = angle[i] + w * dt_s
        row = a[i]
        left = sigma[i] - (row[0] * lam[0] + row[1] * lam[1] + row[2] * lam[2])
        # the slip speed the impulses left: past the creep law's (left) plus the creep's
        slip[i] = slip[i] + abs(left + compliance[i] * li) * dt_s
        if powered and servo:                       # no count is lost unless the drive trips
            faults = wheels.drive_fault[i] | following_error_faults(
                motor, command_steps[i] - lost[i] - q * steps_per_rad)
            wheels.drive_fault[i] = faults
            if any_true(faults):
                lost[i] = where(faults, free_rotor_lost_steps(command_steps[i], q, motor),
                                lost[i])
        elif powered:
            lost[i] = lost[i] + pole_slips(command_steps[i] - lost[i] - q * steps_per_rad)
        else:
            lost[i] = free_rotor_lost_steps(command_steps[i], q, motor)
        last_command[i] = command_steps[i]
    wheels.acc_prev = wheels.acc_robot
    wheels.acc_robot = (fx / wheels.mass_kg, fy / wheels.mass_kg)
    return c * fx - s * fy, s * fx + c * fy, tq
