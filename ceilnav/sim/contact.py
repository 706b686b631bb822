"""The sandbox's wheel-floor contacts: normal loads, rollers, Coulomb-limited traction.

- **Normal loads.** The static distribution over the three contacts that puts
  the centre of mass where it is; with a centre of mass above the floor the
  last substep's acceleration shifts load (load transfer).
- **Rollers.** Across its drive direction an omni wheel rolls freely on its
  rollers against a small Coulomb resistance ``roller_mu N``, regularised
  below 1 mm/s.
- **Carpet drift.** A pile carries a rolling wheel's contact along the pile
  direction at ``drift`` times its rim speed, as if the ground moved under the
  wheel; slip and roller speeds are taken relative to that ground.
- **Traction.** The rim speed ``R w`` minus the contact point's speed along
  the drive direction is the slip. The impulses along the three drive
  directions that make all three slips zero at the end of the substep solve
  ``A lam = sigma`` (:func:`traction_matrix`: the body's mass and inertia and
  the wheels' effective inertias); each is clamped to ``mu N dt`` (Coulomb),
  so a wheel asked for more slips. This is the pymunk tank example's idea (a
  velocity constraint with a ``max_force``) written for three directional
  contacts.

Every function is elementwise (:mod:`ceilnav.sim.elementwise`): one robot's
floats, or numpy arrays of N robots; a 3 x 3 matrix is a tuple of three rows
of three such values.

References
----------
.. [1] Shih & Ku (2016), eq. (4) (where the wheels sit and drive).
"""

from __future__ import annotations

from .elementwise import any_true, clip, cos_sin, where

__all__ = ["G_M_S2", "normal_loads", "ground_velocity", "roller_force", "traction_matrix",
           "inverse3", "traction_impulses"]

G_M_S2 = 9.80665
#: Lateral speed below which the rollers' Coulomb resistance is proportional to it.
ROLLER_REGULARISATION_M_S = 1e-3


def normal_loads(load_matrix_inv, mass_kg, com_robot, com_height_m, acc_robot):
    """The three wheels' normal loads (N) under an acceleration of the centre of mass.

    Moments about the robot frame's axes: the loads ``N_i`` at the contacts
    ``(x_i, y_i)`` carry ``m g`` and the moments ``m g c - m h a`` of the
    centre of mass ``c`` at height ``h`` accelerating at ``a`` (robot frame);
    ``load_matrix_inv`` inverts ``[1; x_i; y_i]``. A wheel cannot pull: a
    negative load is 0.
    """
    (cx, cy), (ax, ay) = com_robot, acc_robot
    b = (mass_kg * G_M_S2, mass_kg * (G_M_S2 * cx - com_height_m * ax),
         mass_kg * (G_M_S2 * cy - com_height_m * ay))
    out = []
    for row in load_matrix_inv:
        load = row[0] * b[0] + row[1] * b[1] + row[2] * b[2]
        out.append(where(load > 0.0, load, 0.0))
    return out


def ground_velocity(drift, drift_direction_rad, rim_speed_m_s, theta_rad):
    """Robot-frame velocity of the ground under a wheel on a drifting pile: ``(gx, gy)``."""
    g = drift * abs(rim_speed_m_s)
    c, s = cos_sin(drift_direction_rad - theta_rad)
    return g * c, g * s


def roller_force(roller_mu, load_n, v_lateral_m_s):
    """The rollers' resistance to a lateral contact speed (N, along the roller direction)."""
    return -roller_mu * load_n * clip(v_lateral_m_s / ROLLER_REGULARISATION_M_S, -1.0, 1.0)


def traction_matrix(body_matrix, radius_m, j_eff_kg_m2):
    """A of the slip equations ``sigma_after = sigma - A lam`` (impulses ``lam`` along d).

    ``A = diag(R_i^2 / J_i) + B`` with the body's part ``B = D D^T / m + k k^T / I``
    (:meth:`ceilnav.sim.physics_params.ContactModel.body_matrix`): an
    impulse at wheel i slows its rim by ``R_i^2 lam_i / J_i`` and speeds up
    every contact through the body's translation and rotation.
    """
    (b00, b01, b02), (b10, b11, b12), (b20, b21, b22) = body_matrix
    r0, r1, r2 = radius_m
    j0, j1, j2 = j_eff_kg_m2
    return ((b00 + r0 * r0 / j0, b01, b02),
            (b10, b11 + r1 * r1 / j1, b12),
            (b20, b21, b22 + r2 * r2 / j2))


def inverse3(a):
    """The inverse of a 3 x 3 matrix by cofactors."""
    (a00, a01, a02), (a10, a11, a12), (a20, a21, a22) = a
    c00, c01, c02 = a11 * a22 - a12 * a21, a12 * a20 - a10 * a22, a10 * a21 - a11 * a20
    d = a00 * c00 + a01 * c01 + a02 * c02
    return ((c00 / d, (a02 * a21 - a01 * a22) / d, (a01 * a12 - a02 * a11) / d),
            (c01 / d, (a00 * a22 - a02 * a20) / d, (a02 * a10 - a00 * a12) / d),
            (c02 / d, (a01 * a20 - a00 * a21) / d, (a00 * a11 - a01 * a10) / d))


def _times(a, x):
    """The matrix ``a`` times the vector ``x``."""
    (a00, a01, a02), (a10, a11, a12), (a20, a21, a22) = a
    x0, x1, x2 = x
    return [a00 * x0 + a01 * x1 + a02 * x2, a10 * x0 + a11 * x1 + a12 * x2,
            a20 * x0 + a21 * x1 + a22 * x2]


def traction_impulses(a, a_inv, sigma, limit):
    """Traction impulses of one substep under the wheels' Coulomb limits (N s, along d).

    ``lam = A^-1 sigma`` stops every rim slipping; where a wheel's impulse
    exceeds its ``limit`` (``mu N dt``) it is clamped there and the others are
    solved again with it fixed, until no free wheel exceeds its limit (at most
    three rounds: a wheel once clamped stays clamped).

    A clamped wheel is never released: when clamping another lowers the
    impulse it needs below its limit, it keeps the limit and its slip is
    driven past zero (left slip opposite to its impulse), which Coulomb
    friction would not do. On a wet floor's rectangular start about a quarter
    of the clamped wheel-substeps end so, by up to 0.08 m/s; an exact
    solution of the three-wheel friction problem would release such wheels.

    Parameters
    ----------
    a, a_inv : 3 x 3 matrices
        :func:`traction_matrix` and its inverse (:func:`inverse3`).
    sigma, limit : sequences of three values
        Slip speed before the impulses (m/s) and Coulomb limits (N s).
    """
    lam = _times(a_inv, sigma)
    over = [abs(lam[0]) > limit[0], abs(lam[1]) > limit[1], abs(lam[2]) > limit[2]]
    if not any_true(over[0] | over[1] | over[2]):
        return lam                    # every wheel grips
    clamped = over
    for _ in range(3):
        fixed = [where(clamped[i], clip(lam[i], -limit[i], limit[i]), 0.0) for i in range(3)]
        # clamped wheels: identity rows with their fixed impulse; free wheels: their slip
        # equation with the clamped impulses moved to the right-hand side
        rhs = [where(clamped[i], fixed[i], sigma[i] - (
            a[i][0] * fixed[0] + a[i][1] * fixed[1] + a[i][2] * fixed[2])) for i in range(3)]
        m = tuple(tuple(where(clamped[i], float(i == j), where(clamped[j], 0.0, a[i][j]))
                        for j in range(3)) for i in range(3))
        lam = _times(inverse3(m), rhs)
        # a clamped wheel sits at its limit: only free wheels can be over it now
        over = [abs(lam[i]) > limit[i] for i in range(3)]
        if not any_true(over[0] | over[1] | over[2]):
            break
        clamped = [clamped[i] | over[i] for i in range(3)]
    return [clip(lam[i], -limit[i], limit[i]) for i in range(3)]
