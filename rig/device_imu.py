"""What a device's IMU reads on the rig: the exact reading, with seeded noise, bias and latency.

rig.emulate forms the exact reading at each device's mount every physics step (the
tool's angular rate and the mount's specific force, tool frame). A real MEMS IMU adds
white noise, a constant bias per axis and the delay of its digital low-pass filter; this
module adds them, seeded, to what the devices see (the rig's own physics is untouched).

Defaults: an InvenSense MPU-6050 (MPU-6000/6050 product specification, PS-MPU-6000A-00
rev. 3.4): gyroscope rate-noise density 0.005 deg/s/sqrt(Hz) and accelerometer noise
density 400 ug/sqrt(Hz), taken over the 188 Hz bandwidth of its digital low-pass filter
setting 1 (0.069 deg/s and 0.054 m/s^2 RMS per sample), whose delay (1.9 ms gyroscope,
2.0 ms accelerometer) is the latency, 2 ms. The bias of each axis is drawn (seeded)
uniformly within a range. Its default is 0: a device zeroes its gyroscope and
accelerometer at power-on, and the datasheet states no residual after that. The
datasheet's initial zero-rate and zero-g tolerances, +/-20 deg/s and +/-50 mg (X, Y;
+/-80 mg for Z), are what an uncalibrated part shows: set them to see one (they take an
active orthosis's AB/AD suppression from about 15 to 5 dB, its estimator's leaky integral
passing the bias as an offset).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["DeviceImu", "ImuSettings"]

_G = 9.80665


@dataclass(frozen=True)
class ImuSettings:
    """RMS noise per sample, bias range (per axis, drawn uniformly within +/-) and
    latency of a device's IMU, SI units (module docstring for the defaults)."""

    gyro_noise: float = math.radians(0.005 * math.sqrt(188.0))
    accel_noise: float = 400e-6 * _G * math.sqrt(188.0)
    gyro_bias_range: float = 0.0
    accel_bias_range: float = 0.0
    latency_s: float = 2e-3
    seed: int = 0


class DeviceImu:
    """The readings of ``devices`` IMUs over a run of ``steps`` physics steps.

    :meth:`read` takes the exact tool rate (3,) and each device's specific force (n, 3)
    of a step and returns what the IMUs deliver then: the reading of ``latency`` steps
    ago with its noise and bias (the first steps repeat the first reading).
    """

    def __init__(self, settings: ImuSettings, devices: int, physics_hz: float,
                 steps: int) -> None:
        rng = np.random.default_rng(settings.seed)
        width = 3 + 3 * devices
        self.delay = round(settings.latency_s * physics_hz)
        scale = np.concatenate(([settings.gyro_noise] * 3, [settings.accel_noise] * width))[
            :width]
        self._noise = rng.standard_normal((steps + 1, width)) * scale
        bias_range = np.concatenate(([settings.gyro_bias_range] * 3,
                                     [settings.accel_bias_range] * (width - 3)))
        self.bias = rng.uniform(-1.0, 1.0, width) * bias_range
        self._line = np.zeros((self.delay + 1, width))
        self._step = 0

    def read(self, exact: np.ndarray) -> np.ndarray:
        """exact (3 + 3 n,) [rate; forces] -> the delivered reading (a new array)."""
        line = self._line
        if self._step == 0:
            line[:] = exact
        line[self._step % line.shape[0]] = exact
        self._step += 1
        delayed = line[self._step % line.shape[0]]
        return delayed + self.bias + self._noise[min(self._step - 1, self._noise.shape[0] - 1)]
