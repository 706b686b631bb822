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
- **Traction (creep, then Coulomb).** The rim speed ``R w`` minus the contact
  point's speed along the drive direction is the slip speed ``s``. A rolling
  contact transmits traction through the elastic deformation of its patch,
  so some slip comes with any traction (creep), and the patch slides whole at
  ``mu N``. The brush model [2]_ (sect. 3.2) gives, for a patch of length
  ``2a`` and tread stiffness ``c_p`` per unit length, the longitudinal force
  ``F = C kappa`` at small slip ratio ``kappa = s / V`` (``V`` the rolling
  speed), with the slip stiffness ``C_kappa = 2 c_p a^2``, and a force that
  saturates at ``mu N``. We keep its linear part up to the limit
  (linear-then-Coulomb, the brush curve's tangent at 0 clipped at ``mu N``):
  ``F = clip(C N s / V, -mu N, mu N)`` with ``C = C_kappa / N`` the
  normalised slip stiffness of the floor's :class:`ceilnav.sim.floor.Surface`
  (``slip_stiffness``). Over a substep of ``dt`` the impulse ``lam = F dt`` and
  the slip it leaves are solved implicitly (backward Euler, stable at any
  substep): ``s = e lam`` with the compliance ``e = V / (C N dt)``
  (:func:`creep_compliance`), so the impulses along the three drive directions
  solve ``(A + E) lam = sigma`` (:func:`traction_matrix`: the body's mass and
  inertia, the wheels' effective inertias and the compliances ``E``), each
  limited to ``mu N dt`` (Coulomb) with a wheel at its limit released again
  when the others no longer ask it for that much (:func:`traction_impulses`).
  At constant speed the rollers' drag must still be carried, so a wheel keeps
  a small steady slip ``s = F V / (C N)``; a rigid contact (``C`` very
  large) is the pymunk tank example's velocity constraint with a
  ``max_force``.

Every function is elementwise (:mod:`ceilnav.sim.elementwise`): one robot's
floats, or numpy arrays of N robots; a 3 x 3 matrix is a tuple of three rows
of three such values.

References
----------
.. [1] Shih & Ku (2016), eq. (4) (where the wheels sit and drive).
.. [2] H. B. Pacejka, *Tire and Vehicle Dynamics*, 3rd ed., Butterworth-Heinemann
   (2012), ch. 3 "Theory of steady-state slip force and moment generation"
   (the brush model; its slip stiffness ``C_Fkappa = 2 c_px a^2``).
"""

from __future__ import annotations

from .elementwise import any_true, at_least, clip, cos_sin, where

__all__ = ["G_M_S2", "CREEP_MIN_ROLLING_M_S", "MAX_ACTIVE_SET_ROUNDS", "normal_loads",
           "ground_velocity", "roller_force", "creep_compliance", "traction_matrix", "inverse3",
           "traction_impulses"]

G_M_S2 = 9.80665
#: Lateral speed below which the rollers' Coulomb resistance is proportional to it.
ROLLER_REGULARISATION_M_S = 1e-3
#: Rolling speed below which the creep law takes the rolling speed as this (the slip
#: ratio ``s / V`` is undefined at standstill; 1 cm/s is a tenth of the robot's speed).
CREEP_MIN_ROLLING_M_S = 0.01
#: Most rounds of the traction's active-set solve (three wheels settle in two or three).
MAX_ACTIVE_SET_ROUNDS = 8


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


def creep_compliance(slip_stiffness, load_n, rolling_m_s, dt_s: float):
    """The compliance ``e`` of a wheel's creep over a substep (m/s of slip per N s of impulse).

    Linear-then-Coulomb creep (see the module's docstring): below saturation the
    traction is ``F = C N s / V`` (``C`` the normalised slip stiffness, ``s``
    the slip speed, ``V`` the rolling speed, at least
    :data:`CREEP_MIN_ROLLING_M_S`), so an impulse ``lam = F dt`` leaves the slip
    ``s = e lam`` with ``e = V / (C N dt)``. An unloaded wheel (``N = 0``)
    gets a compliance so large that it transmits nothing (its Coulomb limit is
    0 anyway).
    """
    v = at_least(abs(rolling_m_s), CREEP_MIN_ROLLING_M_S)
    n = at_least(load_n, 1e-9)
    return v / (slip_stiffness * n * dt_s)


def traction_matrix(body_matrix, radius_m, j_eff_kg_m2, compliance=(0.0, 0.0, 0.0)):
    """A of the slip equations ``sigma - A lam = e lam`` (impulses ``lam`` along d).

    ``A = diag(R_i^2 / J_i + e_i) + B`` with the body's part ``B = D D^T / m + k k^T / I``
    (:meth:`ceilnav.sim.physics_params.ContactModel.body_matrix`): an
    impulse at wheel i slows its rim by ``R_i^2 lam_i / J_i`` and speeds up
    every contact through the body's translation and rotation; ``e_i``
    (:func:`creep_compliance`) is the slip the creep law leaves per unit of
    impulse (0: a rigid contact).
    """
    (b00, b01, b02), (b10, b11, b12), (b20, b21, b22) = body_matrix
    r0, r1, r2 = radius_m
    j0, j1, j2 = j_eff_kg_m2
    e0, e1, e2 = compliance
    return ((b00 + r0 * r0 / j0 + e0, b01, b02),
            (b10, b11 + r1 * r1 / j1 + e1, b12),
            (b20, b21, b22 + r2 * r2 / j2 + e2))


def inverse3(a):
    """The inverse of a 3 x 3 matrix by cofactors.

    A symmetric matrix given with its lower triangle holding the very objects of
    its upper one (as :func:`traction_matrix` keeps them from a symmetric body
    matrix) gets its symmetric inverse with the upper cofactors only: the lower
    ones are the same products in the other order, so the same numbers.
    """
    (a00, a01, a02), (a10, a11, a12), (a20, a21, a22) = a
    c00, c01, c02 = a11 * a22 - a12 * a21, a12 * a20 - a10 * a22, a10 * a21 - a11 * a20
    d = a00 * c00 + a01 * c01 + a02 * c02
    if a10 is a01 and a20 is a02 and a21 is a12:
        i01, i02, i12 = c01 / d, c02 / d, (a02 * a10 - a00 * a12) / d
        return ((c00 / d, i01, i02),
                (i01, (a00 * a22 - a02 * a20) / d, i12),
                (i02, i12, (a00 * a11 - a01 * a10) / d))
    return ((c00 / d, (a02 * a21 - a01 * a22) / d, (a01 * a12 - a02 * a11) / d),
            (c01 / d, (a00 * a22 - a02 * a20) / d, (a02 * a10 - a00 * a12) / d),
            (c02 / d, (a01 * a20 - a00 * a21) / d, (a00 * a11 - a01 * a10) / d))


def _times(a, x):
    """The matrix ``a`` times the vector ``x``."""
    (a00, a01, a02), (a10, a11, a12), (a20, a21, a22) = a
    x0, x1, x2 = x
    return [a00 * x0 + a01 * x1 + a02 * x2, a10 * x0 + a11 * x1 + a12 * x2,
            a20 * x0 + a21 * x1 + a22 * x2]


def _free_block(a, clamped):
    """``a`` with the rows and columns of the ``clamped`` wheels those of the identity.

    A lower triangle that holds its upper one's objects (a symmetric ``a``, see
    :func:`inverse3`) is given the upper's results.
    """
    m = [[where(clamped[0], 1.0, a[0][0]), None, None],
         [None, where(clamped[1], 1.0, a[1][1]), None],
         [None, None, where(clamped[2], 1.0, a[2][2])]]
    for i, j in ((0, 1), (0, 2), (1, 2)):
        either = clamped[i] | clamped[j]
        m[i][j] = where(either, 0.0, a[i][j])
        m[j][i] = m[i][j] if a[j][i] is a[i][j] else where(either, 0.0, a[j][i])
    return m


def traction_impulses(a, a_inv, sigma, limit):
    """Traction impulses of one substep under the wheels' creep and Coulomb limits (N s, along d).

    Solves the linear-then-Coulomb law implicitly: each wheel's impulse is
    ``lam_i = clip(s_i / e_i, -L_i, L_i)`` of the slip ``s_i`` it leaves, with
    ``s = sigma - (A - E) lam`` (``a`` is :func:`traction_matrix` with the
    compliances ``E`` on its diagonal). With ``left = sigma - a lam`` a wheel
    is either **free** (``left_i = 0``, ``|lam_i| <= L_i``) or **clamped** at
    ``lam_i = +-L_i`` with its ``left_i`` of the same sign (the creep law asks
    for more than the limit). Since ``a`` is symmetric positive definite this
    box-constrained problem has one solution (it minimises
    ``lam^T a lam / 2 - sigma^T lam`` over the box), found by a primal-dual
    active set: solve with the clamped set fixed, clamp every free wheel over
    its limit, **release** every clamped wheel whose ``left`` has turned
    against its impulse, repeat until nothing changes (two or three rounds;
    at most :data:`MAX_ACTIVE_SET_ROUNDS`).

    Parameters
    ----------
    a, a_inv : 3 x 3 matrices
        :func:`traction_matrix` and its inverse (:func:`inverse3`).
    sigma, limit : sequences of three values
        Slip speed before the impulses (m/s) and Coulomb limits ``mu N dt`` (N s).

    References
    ----------
    .. [1] M. Hintermüller, K. Ito, K. Kunisch (2002), "The primal-dual active set
       strategy as a semismooth Newton method", SIAM J. Optim. 13(3), 865-888.
    """
    lam = _times(a_inv, sigma)
    over = [abs(lam[0]) > limit[0], abs(lam[1]) > limit[1], abs(lam[2]) > limit[2]]
    if not any_true(over[0] | over[1] | over[2]):
        return lam                    # every wheel within its limit
    # the clamped set as signs: +1 / -1 at the upper / lower limit, 0 free
    side = [where(over[i], where(lam[i] > 0.0, 1.0, -1.0), 0.0) for i in range(3)]
    for _ in range(MAX_ACTIVE_SET_ROUNDS):
        clamped = [side[i] != 0.0 for i in range(3)]
        fixed = [side[i] * limit[i] for i in range(3)]
        # clamped wheels: identity rows with their fixed impulse; free wheels: their slip
        # equation with the clamped impulses moved to the right-hand side
        rhs = [where(clamped[i], fixed[i], sigma[i] - (
            a[i][0] * fixed[0] + a[i][1] * fixed[1] + a[i][2] * fixed[2])) for i in range(3)]
        m = _free_block(a, clamped)
        lam = _times(inverse3(m), rhs)
        left = [sigma[i] - (a[i][0] * lam[0] + a[i][1] * lam[1] + a[i][2] * lam[2])
                for i in range(3)]
        over = [(side[i] == 0.0) & (abs(lam[i]) > limit[i]) for i in range(3)]
        release = [clamped[i] & (side[i] * left[i] < 0.0) for i in range(3)]
        if not any_true(over[0] | over[1] | over[2] | release[0] | release[1] | release[2]):
            break
        side = [where(release[i], 0.0, where(over[i], where(lam[i] > 0.0, 1.0, -1.0), side[i]))
                for i in range(3)]
    return [clip(lam[i], -limit[i], limit[i]) for i in range(3)]
