"""Proprioceptive sensors a simulator may carry: a yaw gyro and a compass (numpy only).

The paper's future work: "install odometer and compass sensors to the mobile
robot" (section 6). A sensor model is a frozen dataclass of parameters; the
simulator owns its running state (a sampler built from the run's seeded
``rng``), so the same seed gives the same readings. Sensors are configured on
any :class:`ceilnav.sim.SteppedSimulator` with ``sensors=(Gyro(), Compass())``
and fill :attr:`ceilnav.sim.Frame.readings`:

``readings["gyro_rad_s"]``, ``readings["gyro_dt_s"]``, ``readings["gyro_t_s"]``
    The yaw-rate samples taken since the previous captured frame (float
    arrays (n,)): each is the *mean* true rate over its sample interval
    ``dt`` (an integrating MEMS gyro behind its anti-alias filter), plus the
    bias and white noise; ``gyro_t_s`` is the end of each interval. The
    intervals are contiguous, so ``sum(rate * dt)`` is the gyro's heading
    change between frames.
``readings["compass_rad"]``
    One heading per frame (float array (1,)): true heading plus the local
    magnetic disturbance at the robot's true position plus white noise,
    wrapped to [-pi, pi).

The simulator feeds the samplers the *true* heading at the sample instants
(:meth:`GyroSampler.sample_many`) and the true pose at a frame
(:meth:`CompassSampler.read`); guidance sees only the readings.

Default values (typical of a consumer 6-axis MEMS IMU, not one part's guarantee)
----------------------------------------------------------------------------------
- Gyro rate noise density 0.007 deg/s/sqrt(Hz): consumer 6-axis IMU datasheets
  give 0.005 (InvenSense MPU-6050 product specification, "rate noise spectral
  density") to 0.007 (Bosch BMI160 datasheet, "output noise") deg/s/sqrt(Hz);
  0.007 is the upper, less flattering end.
- Residual bias 0.05 deg/s: the datasheets' zero-rate offset (up to +-3 deg/s
  for the BMI160, +-20 deg/s for the MPU-6050) is removed by the usual
  stand-still calibration at power-up; what stays is the in-run drift with
  temperature (BMI160: 0.05 deg/s/K typical), i.e. a few hundredths of a
  degree per second over the first minutes.
- Bias random walk 0.002 deg/s/sqrt(s): the order of magnitude of the rate
  random walk read off Allan-deviation plots of consumer MEMS gyros (bias
  instability of 5-20 deg/h); the datasheets do not state it.
- Sample rate 100 Hz: a common output data rate for a robot's IMU loop.
- Compass heading noise 1 deg: a calibrated 3-axis magnetometer (hard and soft
  iron removed) in a quiet place; indoors, steel and wiring add local
  disturbances of several degrees to tens of degrees, modelled by
  :class:`MagneticDisturbance` zones.

References
----------
.. [1] Shih & Ku (2016), section 6 (future work).
.. [2] InvenSense, MPU-6000/MPU-6050 Product Specification rev. 3.4, table 6.1.
.. [3] Bosch Sensortec, BMI160 datasheet, table 3 (gyroscope).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..frames import wrap_angle

__all__ = ["Gyro", "Compass", "MagneticDisturbance", "GyroSampler", "CompassSampler",
           "check_sensors"]


def _finite(owner: str, name: str, value, *, positive: bool = False, nonneg: bool = False):
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ValueError(f"{owner}.{name} must be a number, got {value!r}")
    v = float(value)
    if not math.isfinite(v):
        raise ValueError(f"{owner}.{name} must be finite, got {value!r}")
    if positive and not v > 0:
        raise ValueError(f"{owner}.{name} must be > 0, got {value!r}")
    if nonneg and v < 0:
        raise ValueError(f"{owner}.{name} must be >= 0, got {value!r}")
    return v


@dataclass(frozen=True)
class Gyro:
    """A yaw-rate gyro: several samples per camera frame, white noise, bias, bias walk.

    Parameters
    ----------
    rate_hz : float
        Output data rate (samples per second), 100 Hz.
    noise_density_rad_s_rthz : float
        White rate noise density, rad/s/sqrt(Hz) (0.007 deg/s/sqrt(Hz)); a
        sample of interval ``dt`` has standard deviation ``density / sqrt(dt)``.
    bias_rad_s : float
        Bias at power-up, rad/s (0.05 deg/s residual after calibration).
    bias_walk_rad_s_rts : float
        Bias random walk, rad/s/sqrt(s) (0.002 deg/s/sqrt(s)).

    See the module docstring for where the numbers come from.
    """

    rate_hz: float = 100.0
    noise_density_rad_s_rthz: float = math.radians(0.007)
    bias_rad_s: float = math.radians(0.05)
    bias_walk_rad_s_rts: float = math.radians(0.002)

    def __post_init__(self) -> None:
        _finite("Gyro", "rate_hz", self.rate_hz, positive=True)
        _finite("Gyro", "noise_density_rad_s_rthz", self.noise_density_rad_s_rthz, nonneg=True)
        _finite("Gyro", "bias_rad_s", self.bias_rad_s)
        _finite("Gyro", "bias_walk_rad_s_rts", self.bias_walk_rad_s_rts, nonneg=True)

    def sampler(self, rng: np.random.Generator, f_in_hz: float) -> GyroSampler:
        """The running gyro of one simulation, on the motor clock ``f_in_hz``."""
        return GyroSampler(self, rng, f_in_hz)


@dataclass(frozen=True)
class MagneticDisturbance:
    """A disc of the floor where the compass reads ``offset_rad`` more than the true heading.

    Steel furniture, reinforcement or cable runs bend the field locally;
    inside the disc the heading error is the constant ``offset_rad``.

    Parameters
    ----------
    centre_world : tuple of float
        Centre (x_m, y_m) in the world frame.
    radius_m : float
        Radius, > 0.
    offset_rad : float
        Heading offset inside the disc.
    """

    centre_world: tuple[float, float]
    radius_m: float
    offset_rad: float

    def __post_init__(self) -> None:
        try:
            cx, cy = (float(v) for v in self.centre_world)
        except (TypeError, ValueError):
            raise ValueError("MagneticDisturbance.centre_world must be (x_m, y_m), got "
                             f"{self.centre_world!r}") from None
        object.__setattr__(self, "centre_world", (cx, cy))
        _finite("MagneticDisturbance", "radius_m", self.radius_m, positive=True)
        _finite("MagneticDisturbance", "offset_rad", self.offset_rad)

    def contains(self, x_m: float, y_m: float) -> bool:
        """Whether the world point is inside the disc."""
        cx, cy = self.centre_world
        return math.hypot(x_m - cx, y_m - cy) <= self.radius_m


@dataclass(frozen=True)
class Compass:
    """A heading sensor: one reading per camera frame, white noise, local disturbances.

    Parameters
    ----------
    noise_rad : float
        Standard deviation of the heading noise (1 deg).
    disturbances : tuple of MagneticDisturbance
        Zones of the floor where the field is bent (the offsets add up where
        zones overlap); none by default.
    """

    noise_rad: float = math.radians(1.0)
    disturbances: tuple[MagneticDisturbance, ...] = ()

    def __post_init__(self) -> None:
        _finite("Compass", "noise_rad", self.noise_rad, nonneg=True)
        zones = tuple(self.disturbances)
        for z in zones:
            if not isinstance(z, MagneticDisturbance):
                raise ValueError(f"Compass.disturbances must hold MagneticDisturbance, got {z!r}")
        object.__setattr__(self, "disturbances", zones)

    def offset_rad(self, x_m: float, y_m: float) -> float:
        """The disturbance's heading offset at a world point (0 outside every zone)."""
        return float(sum(z.offset_rad for z in self.disturbances if z.contains(x_m, y_m)))

    def sampler(self, rng: np.random.Generator) -> CompassSampler:
        """The running compass of one simulation."""
        return CompassSampler(self, rng)


class GyroSampler:
    """The running state of a :class:`Gyro`: its sample grid, the bias, the buffer of samples.

    Sample j ends at motor cycle ``floor(j f_in / rate_hz)``. The simulator
    asks :meth:`cycles_until` a frame (or a segment's end) for the instants,
    then gives :meth:`sample_many` the true heading at each (the kinematic
    simulator stops its body there; the physics sandbox interpolates within
    its fixed substep, so a gyro does not change how the body is integrated).
    :meth:`next_cycle` and :meth:`sample` do the same one sample at a time.
    """

    def __init__(self, gyro: Gyro, rng: np.random.Generator, f_in_hz: float) -> None:
        self.gyro = gyro
        self._rng = rng
        self._f_in = float(f_in_hz)
        self._j = 1
        self._next = self._cycle_of(1)
        self._prev_cycle = 0
        self._prev_heading: float | None = None
        self._bias = float(gyro.bias_rad_s)
        # the samples since the last flush: rate (rad/s), interval (s), end time (s)
        self._meas: list[float] = []
        self._dts: list[float] = []
        self._ts: list[float] = []

    @property
    def bias_rad_s(self) -> float:
        """The bias now (truth, for scoring)."""
        return self._bias

    def start(self, heading_rad: float) -> None:
        """Set the true heading at cycle 0 (the simulator's start pose)."""
        self._prev_heading = float(heading_rad)

    def _cycle_of(self, j: int) -> int:
        return int(math.floor(j * self._f_in / self.gyro.rate_hz))

    def next_cycle(self) -> int:
        """Motor cycle at which the next sample ends."""
        return self._next

    def cycles_until(self, upto_cycle: int) -> list[int]:
        """The motor cycles of the samples not yet taken that end at or before ``upto_cycle``."""
        out = []
        c, j = self._next, self._j
        f_in, rate = self._f_in, self.gyro.rate_hz
        while c <= upto_cycle:
            out.append(c)
            j += 1
            c = int(math.floor(j * f_in / rate))     # :meth:`_cycle_of`
        return out

    def sample(self, cycle: int, heading_rad: float) -> None:
        """Take the sample ending at ``cycle`` given the true (unwrapped) heading there.

        The reading is ``(heading - previous heading) / dt + bias + noise``, the
        mean true rate over the interval; the bias then walks by
        ``bias_walk * sqrt(dt) * N(0, 1)``.
        """
        self.sample_many((cycle,), (heading_rad,))

    def sample_many(self, cycles, headings_rad) -> None:
        """:meth:`sample` for each of ``cycles`` (the next ones, in order) and its true heading.

        One draw from the stream for all of them (white noise and bias walk of
        each sample in turn: the same numbers as one :meth:`sample` at a time).
        """
        n = len(cycles)
        if n == 0:
            return
        g = self.gyro
        f_in = self._f_in
        density, walk = g.noise_density_rad_s_rthz, g.bias_walk_rad_s_rts
        draws = self._rng.standard_normal(2 * n).tolist()
        meas, dts, ts = self._meas, self._dts, self._ts
        prev_c, prev_h, bias = self._prev_cycle, self._prev_heading, self._bias
        for k in range(n):
            cycle, heading = cycles[k], float(headings_rad[k])
            dt = (cycle - prev_c) / f_in
            root = math.sqrt(dt)
            meas.append((heading - prev_h) / dt + bias + density / root * draws[2 * k])
            dts.append(dt)
            ts.append(cycle / f_in)
            bias += walk * root * draws[2 * k + 1]
            prev_c, prev_h = cycle, heading
        self._prev_cycle, self._prev_heading, self._bias = prev_c, prev_h, bias
        self._j += n
        self._next = self._cycle_of(self._j)

    def flush(self) -> dict[str, np.ndarray]:
        """The samples since the last flush, as frame readings; empties the buffer."""
        out = {"gyro_rad_s": np.array(self._meas, dtype=float),
               "gyro_dt_s": np.array(self._dts, dtype=float),
               "gyro_t_s": np.array(self._ts, dtype=float)}
        self._meas, self._dts, self._ts = [], [], []
        return out


class CompassSampler:
    """The running state of a :class:`Compass` (its noise stream)."""

    def __init__(self, compass: Compass, rng: np.random.Generator) -> None:
        self.compass = compass
        self._rng = rng

    def read(self, pose_world) -> dict[str, np.ndarray]:
        """The reading at a true pose: heading + disturbance + noise, wrapped."""
        x, y, th = (float(v) for v in pose_world)
        c = self.compass
        z = th + c.offset_rad(x, y) + c.noise_rad * float(self._rng.standard_normal())
        return {"compass_rad": np.array([wrap_angle(z)])}


def check_sensors(sensors) -> tuple:
    """Validate a simulator's ``sensors=``: a sequence of at most one Gyro and one Compass.

    Raises
    ------
    ValueError
        For anything else, or two sensors of one kind.
    """
    if sensors is None:
        return ()
    if isinstance(sensors, (Gyro, Compass)):
        sensors = (sensors,)
    try:
        items = tuple(sensors)
    except TypeError:
        raise ValueError(f"sensors must be a sequence of Gyro / Compass, got {sensors!r}") from None
    kinds = [type(s) for s in items]
    for s in items:
        if not isinstance(s, (Gyro, Compass)):
            raise ValueError(f"sensors must hold Gyro or Compass models, got {s!r}")
    if len(set(kinds)) != len(kinds):
        raise ValueError(f"sensors may hold at most one Gyro and one Compass, got {items!r}")
    return items
