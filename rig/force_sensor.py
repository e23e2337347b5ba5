"""The six-axis force/torque sensor at the tool mount, and the compensation of what it carries.

What it reads. The sensor sits between the platform and the tool (PyBullet's reaction
wrench of the fixed ``tool_mount`` joint): the wrench the platform puts on everything
mounted on it (the tool and the devices' rigid payload, rig.payload), about the tool's
centre of mass, in the tool frame. It is sampled at ``rate_hz`` (held between samples),
each sample with seeded Gaussian noise and a constant bias per axis, and delivered
``latency_s`` late (whole samples).

What the admittance controller makes of it. The carried body (mass m, centre c,
inertia I_c about it, base frame) obeys Newton-Euler with the sensor's wrench [F_s; M_s],
the devices' loads [F_d; M_d] and gravity, so the devices' load is

    F_d = m (a_c - g) - F_s
    M_d = I_c alpha + omega x I_c omega + d x m (a_c - g) - M_s

about the tool's centre (d = c - the tool's centre), with a_c = a + alpha x r_c +
omega x (omega x r_c) from the platform's measured twist and its backward difference.
That is model-based compensation: it uses the carried body as the controller believes it
to be (``model``), so a wrong model, the sensor's noise and bias, and the acceleration's
one-step backward difference leave an error, which emulate mode reports
(``sensor_model_error_nm``). What remains moves the virtual wrist (rig.emulate).

Defaults (``ForceSensorSettings``): an ATI Mini40 with calibration SI-40-2 (ATI
Industrial Automation, Mini40 F/T sensor specifications: ranges 40 N (Fx, Fy), 120 N
(Fz), 2 N m; resolution 1/100 N (Fx, Fy), 1/50 N (Fz), 1/4000 N m). The noise is taken as
one resolution step RMS per axis and the bias (after taring) as two (our assumption, not
a datasheet figure); 1 kHz and one sample of latency are an assumed acquisition loop.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from rig.errors import ScenarioError
from rig.inertia import BodyInertia

__all__ = ["MINI40_RESOLUTION", "ForceSensor", "ForceSensorSettings"]

MINI40_RESOLUTION = np.array([1 / 100, 1 / 100, 1 / 50, 1 / 4000, 1 / 4000, 1 / 4000])
"""ATI Mini40 SI-40-2 resolution per axis: N (Fx, Fy, Fz), N m (Tx, Ty, Tz)."""


@dataclass(frozen=True)
class ForceSensorSettings:
    """The sensor's sampling and errors (module docstring for the defaults)."""

    rate_hz: float = 1000.0
    latency_s: float = 1e-3
    noise: tuple[float, ...] = tuple(MINI40_RESOLUTION)  # RMS per axis, N and N m
    bias: tuple[float, ...] = tuple(2 * MINI40_RESOLUTION)  # per axis, N and N m
    seed: int = 0

    def samples_of_latency(self) -> int:
        return round(self.latency_s * self.rate_hz)

    def steps_per_sample(self, physics_hz: float) -> int:
        ratio = physics_hz / self.rate_hz
        steps = round(ratio)
        if steps < 1 or abs(ratio - steps) > 1e-9:
            raise ScenarioError(f"emulate.force_sensor.rate_hz must divide rig.physics_hz "
                                f"({physics_hz:g} Hz), got {self.rate_hz:g}")
        return steps


class ForceSensor:
    """The sampled sensor and its compensation for one run (module docstring).

    ``model`` is the carried body as the controller believes it (platform frame);
    ``tool_centre`` the sensor's reference point, platform frame; ``pivot`` the wrist
    pivot, platform frame.
    """

    def __init__(self, settings: ForceSensorSettings, physics_hz: float, model: BodyInertia,
                 tool_centre: np.ndarray, pivot: np.ndarray, gravity: np.ndarray,
                 steps: int) -> None:
        self.settings = settings
        self.every = settings.steps_per_sample(physics_hz)
        self.physics_hz = physics_hz
        samples = steps // self.every + 2
        rng = np.random.default_rng(settings.seed)
        self._noise = rng.standard_normal((samples, 6)) * np.asarray(settings.noise, float)
        self._bias = np.asarray(settings.bias, dtype=float)
        self._model = np.concatenate(([model.mass], model.centre, model.tensor.ravel()))
        self._points = np.concatenate((np.asarray(tool_centre, float),
                                       np.asarray(pivot, float)))
        self._gravity = np.asarray(gravity, dtype=float)
        delay = settings.samples_of_latency()
        self._line = np.zeros((delay + 1, 9))  # ring of [wrench about the pivot; E^T moment]
        self._sample = 0
        self.held = np.zeros(9)  # what the controller has now: [F; M about pivot; Q (3)]
        self.noiseless = np.zeros(3)  # the latest sample's generalized torques without
        # noise, bias or latency (for the model error)

    def read(self, k: int, row: np.ndarray, previous: np.ndarray | None) -> np.ndarray:
        """The devices' generalized wrist torques (3,) as the controller sees them at step
        k, from the state row after the last step (rig.physics.RigState)."""
        if k % self.every == 0:
            line = self._line
            slot = self._sample % line.shape[0]
            _compensate(row, row if previous is None else previous, self.physics_hz,
                        self._model, self._points, self._gravity, self._noise[self._sample],
                        self._bias, line[slot], self.noiseless)
            self._sample += 1
            # the sample taken ``latency`` samples ago (this one when there is none)
            self.held = line[self._sample % line.shape[0]]
        return self.held[6:]


@numba.njit(cache=True, error_model="numpy")
def _compensate(row, previous, physics_hz, model, points, gravity, noise, bias, out,
                noiseless):
    """One sample: the reading (with noise and bias) less the carried body's modelled
    inertia and weight (module docstring); ``out`` (9) = [F_d; M_d about the pivot;
    E^T M_d], ``noiseless`` (3) the same E^T M_d without noise and bias. The row is
    rig.physics's RigState row: twist at 34:40, tool wrench at 24:30, pose at 18:24,
    orientation quaternion at 58:62. Compiled."""
    x, y, z, w = row[58], row[59], row[60], row[61]
    s = 2.0 / (x * x + y * y + z * z + w * w)
    rotation = np.array([
        [1.0 - s * (y * y + z * z), s * (x * y - z * w), s * (x * z + y * w)],
        [s * (x * y + z * w), 1.0 - s * (x * x + z * z), s * (y * z - x * w)],
        [s * (x * z - y * w), s * (y * z + x * w), 1.0 - s * (x * x + y * y)],
    ])
    omega = row[37:40]
    alpha = (row[37:40] - previous[37:40]) * physics_hz
    acceleration = (row[34:37] - previous[34:37]) * physics_hz
    mass = model[0]
    centre = rotation @ model[1:4]
    tensor = rotation @ model[4:13].reshape((3, 3)) @ rotation.T
    tool_centre = rotation @ points[0:3]
    pivot = rotation @ points[3:6]
    spin = _cross(omega, centre)
    inertial = acceleration + _cross(alpha, centre) + _cross(omega, spin) - gravity
    body_force = mass * inertial
    body_moment = tensor @ alpha + _cross(omega, tensor @ omega) + _cross(
        centre - tool_centre, body_force)
    # the sensor's reading in the base frame, and with its errors
    force_local, moment_local = row[24:27], row[27:30]
    exact_force = rotation @ force_local
    exact_moment = rotation @ moment_local
    read_force = rotation @ (force_local + noise[:3] + bias[:3])
    read_moment = rotation @ (moment_local + noise[3:] + bias[3:])
    theta, psi = row[22], row[23]
    ct, st, cp, sp = math.cos(theta), math.sin(theta), math.cos(psi), math.sin(psi)
    lever = tool_centre - pivot
    for case in range(2):
        if case == 0:
            force = body_force - read_force
            moment = body_moment - read_moment
        else:
            force = body_force - exact_force
            moment = body_moment - exact_moment
        about_pivot = moment + _cross(lever, force)
        # E^T M: rows of E^T are [cp ct, sp ct, -st], [-sp, cp, 0], [0, 0, 1]
        q1 = cp * ct * about_pivot[0] + sp * ct * about_pivot[1] - st * about_pivot[2]
        q2 = -sp * about_pivot[0] + cp * about_pivot[1]
        q3 = about_pivot[2]
        if case == 0:
            out[0:3] = force
            out[3:6] = about_pivot
            out[6], out[7], out[8] = q1, q2, q3
        else:
            noiseless[0], noiseless[1], noiseless[2] = q1, q2, q3


@numba.njit(cache=True, error_model="numpy", inline="always")
def _cross(u, v):
    return np.array([u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2],
                     u[0] * v[1] - u[1] * v[0]])
