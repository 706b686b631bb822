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
