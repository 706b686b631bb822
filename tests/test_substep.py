"""The substep: one default for both integrators, chosen where a start's results have converged."""

import math

import pytest

from ceilnav.robot import RobotParams
from ceilnav.sim.batch import CONVERGENCE_TOLERANCE, convergence
from ceilnav.sim.floor import SURFACES
from ceilnav.sim.physics import PhysicsSimulator
from ceilnav.sim.physics_params import DriveParams
from ceilnav.sim.substep import MIN_SUBSTEP_HZ, SUBSTEP_CYCLES


@pytest.mark.parametrize("floor", ["tile", "wet", "carpet"])
@pytest.mark.parametrize("drive", [None, DriveParams.synchronous()], ids=["servo", "synchronous"])
def test_the_default_substep_is_within_the_tolerance_of_a_4x_finer_one(floor, drive):
    assert SUBSTEP_CYCLES % 4 == 0
    default, finer = convergence((SUBSTEP_CYCLES, SUBSTEP_CYCLES // 4),
                                 surface=SURFACES[floor], directions=6, drive=drive)
    assert default.cycles == SUBSTEP_CYCLES and finer.cycles == SUBSTEP_CYCLES // 4
    assert default.yaw_change < CONVERGENCE_TOLERANCE
    assert default.lateral_change < CONVERGENCE_TOLERANCE
    assert math.isnan(finer.yaw_change)                   # nothing 4x finer in the table
    # the start really turns the robot and moves it sideways: the comparison is not of zeros
    assert default.yaw_rad > math.radians(0.05) and default.lateral_m > 1e-4


def test_a_coarse_substep_has_not_converged():
    coarse, _ = convergence((64, 16), surface=SURFACES["tile"], directions=6)
    assert max(coarse.yaw_change, coarse.lateral_change) > CONVERGENCE_TOLERANCE


def test_both_integrators_use_the_one_default():
    p = RobotParams()
    assert PhysicsSimulator(None).substep_hz == 2 * p.max_step_rate_hz / SUBSTEP_CYCLES
    with pytest.raises(ValueError, match="cycles must be whole numbers"):
        convergence((0,))
    with pytest.raises(ValueError, match="cycles must be whole numbers"):
        convergence((int(2 * p.max_step_rate_hz / MIN_SUBSTEP_HZ) + 1,))


def test_a_shared_lower_triangle_gives_the_general_inverse_bit_for_bit():
    # inverse3 computes a symmetric matrix's cofactors once when its lower triangle holds
    # the upper's objects (as the wheels' traction matrix does); the numbers must be those
    # of the general cofactors, for one robot's floats and N robots' arrays
    import numpy as np

    from ceilnav.sim.contact import inverse3

    rng = np.random.default_rng(4)
    for _ in range(200):
        g = rng.normal(size=(3, 3, 5))
        s = np.einsum("ikn,jkn->ijn", g, g) + 0.1 * np.eye(3)[:, :, None]   # (3, 3, N) SPD
        shared = [[s[i, j] for j in range(3)] for i in range(3)]
        shared[1][0], shared[2][0], shared[2][1] = shared[0][1], shared[0][2], shared[1][2]
        copied = [[s[j, i].copy() if i < j else s[i, j] for j in range(3)] for i in range(3)]
        assert shared[1][0] is shared[0][1] and copied[1][0] is not copied[0][1]
        np.testing.assert_array_equal(np.array(inverse3(shared)), np.array(inverse3(copied)))
        one = [[float(x[0]) for x in row] for row in shared]
        one[1][0], one[2][0], one[2][1] = one[0][1], one[0][2], one[1][2]
        general = [[float(s[i, j, 0]) for j in range(3)] for i in range(3)]
        assert inverse3(one) == tuple(tuple(r) for r in inverse3(general))
        assert np.allclose(np.einsum("ijn,jkn->ikn", np.array(inverse3(shared)), s),
                           np.eye(3)[:, :, None])


def test_at_least_and_at_most_are_the_where_and_clip_they_replace_bit_for_bit():
    # the one-operation floors and caps the wheel model uses must give exactly the values of
    # where(x > lo, x, lo) (lo != 0) and of clip(x, 0, hi) for x >= 0, nan included
    import numpy as np

    from ceilnav.sim.elementwise import at_least, at_most, clip, where

    rng = np.random.default_rng(5)
    x = np.concatenate([rng.normal(scale=0.05, size=500), [0.0, -0.0, 0.01, 1e-9, np.nan,
                                                           np.inf, -np.inf]])
    for lo in (0.01, 1e-9, -0.3):
        want = np.where(x > lo, x, lo)
        assert at_least(x, lo).tobytes() == want.tobytes()
        got = np.array([at_least(float(v), lo) for v in x])
        assert got.tobytes() == np.array([where(bool(v > lo), float(v), lo) for v in x]).tobytes()
        assert got.tobytes() == want.tobytes()
    t = np.abs(x) * 300.0                      # torques >= 0, some past the cap
    for hi in (15.0, np.inf):
        want = clip(t, 0.0, hi)
        assert at_most(t, hi).tobytes() == want.tobytes()
        got = np.array([at_most(float(v), hi) for v in t])
        assert got.tobytes() == np.array([clip(float(v), 0.0, hi) for v in t]).tobytes()
