"""The physics sandbox samples its gyro without cutting its fixed substep grid."""

import numpy as np

from ceilnav.sim.drive import SteppedSimulator
from ceilnav.sim.physics import SURFACES, Floor, FloorZone, PhysicsSimulator
from ceilnav.sim.sensors import Gyro

QUIET = Gyro(noise_density_rad_s_rthz=0.0, bias_rad_s=0.0, bias_walk_rad_s_rts=0.0,
             bias_sd_rad_s=0.0)


class CuttingPhysics(PhysicsSimulator):
    """The sandbox as it was: the substep grid cut at every gyro sample instant."""

    _sample_gyro = SteppedSimulator._sample_gyro


def _drive(factory, gyro=QUIET):
    sim = factory(None, None, (0.1, -0.2, 0.3), np.random.default_rng(3), sensors=(gyro,))
    frames = []
    for rates in ([1.9, 1.9, 1.9], [1.0, -0.5, 0.3], [0.0, 0.0, 0.0], [-2.0, 1.0, 2.0]):
        frames += [sim.step_frame(rates) for _ in range(4)]
    frames += sim.move([0.4, -0.2, 0.1])
    frames += [sim.step_frame([0, 0, 0]) for _ in range(2)]
    return sim, frames


def test_interpolated_samples_integrate_to_the_true_heading():
    grid, fg = _drive(PhysicsSimulator)
    cut, fc = _drive(CuttingPhysics)
    assert len(fg) == len(fc)
    diffs = []
    for a, b in zip(fg, fc, strict=True):
        np.testing.assert_array_equal(a.readings["gyro_t_s"], b.readings["gyro_t_s"])
        np.testing.assert_array_equal(a.readings["gyro_dt_s"], b.readings["gyro_dt_s"])
        diffs.append(np.abs(a.readings["gyro_rad_s"] - b.readings["gyro_rad_s"]))
    diffs = np.concatenate(diffs)
    # where the motion is smooth the two agree far below the gyro's noise
    # (0.014 deg/s/sqrt(Hz): 2.4e-3 rad/s at 100 Hz); at a rate jump the cut grid's
    # partial substeps solve a different slip impulse, so a few samples differ more (the
    # servo's loop settles for about 90 ms after each new rate: a fifth of the samples)
    assert np.median(diffs) < 1e-6 and np.mean(diffs < 1e-4) > 0.75
    assert diffs.max() < 0.05
    # the noise-free samples integrate to the true heading change exactly
    total = sum(float(np.sum(f.readings["gyro_rad_s"] * f.readings["gyro_dt_s"])) for f in fg)
    assert abs(total - (grid.log.pose_world[-1, 2] - grid.log.pose_world[0, 2])) < 1e-12
    # and the cuts moved the robot a little (tens of micrometres): the grid version does not
    assert not np.array_equal(cut.log.pose_world[-1], grid.log.pose_world[-1])
    np.testing.assert_allclose(grid.log.pose_world[-1], cut.log.pose_world[-1], atol=1e-3)


def test_the_grid_is_not_cut_by_the_gyro():
    # the same robot without a gyro drives the very same substeps, to the last bit
    with_gyro, _ = _drive(PhysicsSimulator)
    plain = PhysicsSimulator(None, None, (0.1, -0.2, 0.3), np.random.default_rng(3))
    for rates in ([1.9, 1.9, 1.9], [1.0, -0.5, 0.3], [0.0, 0.0, 0.0], [-2.0, 1.0, 2.0]):
        for _ in range(4):
            plain.step_frame(rates)
    plain.move([0.4, -0.2, 0.1])
    for _ in range(2):
        plain.step_frame([0, 0, 0])
    np.testing.assert_array_equal(with_gyro.log.pose_world[-1], plain.log.pose_world[-1])



class ZonedFloor(PhysicsSimulator):
    """The same tile floor, looked up zone by zone at every substep (a zone far away)."""

    def __init__(self, *args, **kwargs):
        far = FloorZone(((40.0, 40.0), (41.0, 40.0), (41.0, 41.0)), SURFACES["ice"])
        super().__init__(*args, floor=Floor(zones=(far,)), **kwargs)


def test_the_zone_lookup_gives_the_same_run():
    plain, fp = _drive(PhysicsSimulator, Gyro())
    zoned, fz = _drive(ZonedFloor, Gyro())
    np.testing.assert_array_equal(plain.log.pose_world, zoned.log.pose_world)
    np.testing.assert_array_equal(plain.physics_log.slip_m, zoned.physics_log.slip_m)
    assert len(fp) == len(fz)
    for a, b in zip(fp, fz, strict=True):
        for key in ("gyro_rad_s", "gyro_dt_s", "gyro_t_s"):
            np.testing.assert_array_equal(a.readings[key], b.readings[key])
