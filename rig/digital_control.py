"""The digital servo controller: a PID sampled from an encoder, held, and applied late.

What a built rig's microcontroller does, per servo, every control period T = 1/control_hz:

1. read the horn's encoder: the angle plus seeded Gaussian sensor noise, quantized to
   2 pi / counts_per_rev;
2. compute e_k = s_k - y_k (zero within the dead band, if one is set) and the PID,
   V_k = Kp e_k + Ki I_k + D_k, with
   I_k = I_(k-1) + T e_k (not while the last command sat at the supply in the direction
   of e_k: conditional anti-windup) and the derivative filtered by Kd s / (Tf s + 1),
   discretized by backward Euler: D_k = Tf/(Tf + T) D_(k-1) + Kd/(Tf + T) (e_k - e_(k-1));
3. clamp V_k to the supply and apply it ``delay_samples`` periods later (the computation
   delay; 1 by default), held constant until the next command (zero-order hold).

The controller sees only sampled, quantized angles: nothing of the state between samples,
no rate, no prediction. rig.control.digital_pid tunes its gains on the same sampled plant.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from rig.control import PidGains

__all__ = ["DigitalSettings", "SampledPid"]

_NOISE_BLOCK = 4096  # noise samples drawn at a time (one draw per block keeps it cheap)


@dataclass(frozen=True)
class DigitalSettings:
    """How the digital controller samples and acts.

    Parameters
    ----------
    control_hz
        Control rate, Hz; must divide the physics rate.
    delay_samples
        Control periods between reading the encoder and applying the voltage (>= 0).
    encoder_counts_per_rev
        Resolution of the horn's position sensor, counts per revolution.
    sensor_noise
        Standard deviation of the sensor's Gaussian noise before quantization, rad.
    seed
        Seed of the noise.
    dead_band
        Errors smaller than this are taken as zero, rad (a hobby servo's dead band;
        default 0).
    """

    control_hz: float = 1000.0
    delay_samples: int = 1
    encoder_counts_per_rev: int = 4096
    sensor_noise: float = 0.0
    seed: int = 0
    dead_band: float = 0.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.dead_band) and self.dead_band >= 0.0):
            raise ValueError(f"digital: dead_band must be >= 0, got {self.dead_band!r}")
        if not (math.isfinite(self.control_hz) and self.control_hz > 0.0):
            raise ValueError(f"digital: control_hz must be > 0, got {self.control_hz!r}")
        if self.delay_samples < 0:
            raise ValueError(f"digital: delay_samples must be >= 0, got {self.delay_samples!r}")
        if self.encoder_counts_per_rev < 1:
            raise ValueError("digital: encoder_counts_per_rev must be >= 1, got "
                             f"{self.encoder_counts_per_rev!r}")
        if not (math.isfinite(self.sensor_noise) and self.sensor_noise >= 0.0):
            raise ValueError(f"digital: sensor_noise must be >= 0, got {self.sensor_noise!r}")

    @property
    def period(self) -> float:
        """The control period T, s."""
        return 1.0 / self.control_hz

    @property
    def resolution(self) -> float:
        """One encoder count, rad."""
        return 2.0 * math.pi / self.encoder_counts_per_rev

    def steps_per_period(self, physics_hz: float) -> int:
        """Physics steps per control period; ValueError if control_hz does not divide it."""
        ratio = physics_hz / self.control_hz
        steps = round(ratio)
        if steps < 1 or abs(ratio - steps) > 1e-9 * ratio:
            raise ValueError(f"digital: control_hz must divide physics_hz ({physics_hz:g} Hz), "
                             f"got {self.control_hz:g}")
        return steps


class SampledPid:
    """The six servos' sampled PIDs (module docstring); :meth:`sample` once per period."""

    def __init__(self, gains: PidGains, settings: DigitalSettings, supply_voltage: float) -> None:
        self.gains = gains
        self.settings = settings
        self.supply_voltage = supply_voltage
        period = settings.period
        tf = gains.derivative_filter_s
        self._beta = tf / (tf + period)
        self._gamma = gains.kd / (tf + period)
        self.reset()

    def reset(self) -> None:
        """Zero states, an empty delay line (zero volts until the first command arrives)
        and the noise restarted from the seed."""
        self._state = np.zeros(24)  # [derivative, integral, last error, last command]
        self._delay_line = np.zeros((self.settings.delay_samples + 1, 6))
        self._slot_of = np.zeros(1, dtype=np.int64)  # the delay line's next slot
        self._rng = np.random.default_rng(self.settings.seed)
        self._noise = np.zeros((0, 6))
        self._noise_at = 0
        self._no_noise = np.zeros(6)
        self.commands = 0
        self.clamped_commands = np.zeros(6, dtype=np.int64)

    def _next_noise(self) -> np.ndarray:
        """The sensor noise of the next sample (6,), rad, drawn from the seed in blocks."""
        if self._noise_at == len(self._noise):
            self._noise = self._rng.normal(0.0, self.settings.sensor_noise, (_NOISE_BLOCK, 6))
            self._noise_at = 0
        noise = self._noise[self._noise_at]
        self._noise_at += 1
        return noise

    def sample(self, setpoint: np.ndarray, angles: np.ndarray) -> np.ndarray:
        """Read the encoder, compute this period's command, and return the voltage to hold
        over the coming period (the command of ``delay_samples`` periods ago), V."""
        held, at_supply = np.empty(6), np.empty(6, dtype=np.int64)
        self.sample_into(setpoint, angles, held, at_supply)
        return held

    def sample_into(self, setpoint: np.ndarray, angles: np.ndarray, held: np.ndarray,
                    at_supply: np.ndarray) -> bool:
        """:meth:`sample` writing the held voltage into ``held`` (6,) and whether each is
        at the supply into ``at_supply`` (6,) int; True if any is (one compiled call)."""
        gains, settings = self.gains, self.settings
        noise = self._next_noise() if settings.sensor_noise > 0.0 else self._no_noise
        self.commands += 1
        return _sample_and_hold(setpoint, angles, noise, settings.resolution, self._state,
                                gains.kp, gains.ki, self._beta, self._gamma, settings.period,
                                self.supply_voltage, settings.dead_band, self.clamped_commands,
                                self._delay_line, self._slot_of, held, at_supply)


@numba.njit(cache=True, error_model="numpy")
def _sample_and_hold(setpoint, angles, noise, resolution, state, kp, ki, beta, gamma, period,
                     supply, dead_band, clamped_commands, delay_line, slot_of, held,
                     at_supply) -> bool:
    """One period (:func:`_pid_sample`), then the delay line: this period's command goes
    in, the one ``delay_samples`` periods old comes out into ``held``."""
    command = np.empty(6)
    clamped = _pid_sample(setpoint, angles, noise, resolution, state, kp, ki, beta, gamma,
                          period, supply, dead_band, command)
    slot = slot_of[0]
    any_at_supply = False
    for j in range(6):
        clamped_commands[j] += clamped[j]
        delay_line[slot, j] = command[j]
    slot = (slot + 1) % delay_line.shape[0]
    slot_of[0] = slot
    for j in range(6):
        held[j] = delay_line[slot, j]
        at_supply[j] = 1 if abs(held[j]) >= supply else 0
        any_at_supply = any_at_supply or at_supply[j] == 1
    return any_at_supply


@numba.njit(cache=True, error_model="numpy")
def _pid_sample(setpoint, angles, noise, resolution, state, kp, ki, beta, gamma, period,
                supply, dead_band, command):
    """One period of the six PIDs (module docstring, steps 1-3): the encoder reading of
    ``angles`` + ``noise``, then the PID; updates ``state`` in place, writes the clamped
    commands and returns which were clamped (6,) int."""
    clamped = np.zeros(6, dtype=np.int64)
    for j in range(6):
        measured = resolution * np.round((angles[j] + noise[j]) / resolution)
        error = setpoint[j] - measured
        if abs(error) < dead_band:
            error = 0.0
        derivative = beta * state[j] + gamma * (error - state[12 + j])
        last = state[18 + j]
        integral = state[6 + j]
        if not ((last >= supply and error > 0.0) or (last <= -supply and error < 0.0)):
            integral += period * error
        voltage = kp * error + ki * integral + derivative
        if voltage > supply:
            voltage = supply
            clamped[j] = 1
        elif voltage < -supply:
            voltage = -supply
            clamped[j] = 1
        state[j], state[6 + j], state[12 + j], state[18 + j] = derivative, integral, error, voltage
        command[j] = voltage
    return clamped
