"""Brushless (BLDC) servos: a field-oriented current loop under the supply, a digital
position loop on top.

Each servo's horn sits on a brushless motor (through a gear of ratio n, 1 for direct
drive). The motor is taken in its terminal-equivalent form, as maxon's datasheets give it
(terminal resistance R and inductance L phase to phase, torque constant k_t): with the
rotor's field commutated, the torque-producing (q-axis) current i obeys

    L i' = v - R i - k_e n w,        tau = n (k_t i - b n w)

with k_e = k_t (SI: V s/rad = N m/A) the back-EMF constant and w the horn speed. The
driver's current loop is the PI with its zero on the electrical pole (Kp = L w_c,
Ki = R w_c), which with back-EMF compensation makes i' = w_c (i_ref - i): a first-order
loop of bandwidth w_c, as long as the voltage that takes, v = R i + L w_c (i_ref - i) +
k_e n w, is within the limit. The limit is the supply less the voltage the d-axis needs
to hold i_d = 0 at the electrical speed p n w (p pole pairs): |v| <= sqrt(V_s^2 -
(p n w L i)^2). Where the law asks for more, the driver applies the limit (ideal
anti-windup: the PI's integrator holds) and the current follows the R-L equation at that
voltage until the law's voltage is back within it.

The step (:func:`current_step`): the rotor speed is taken as constant over one physics
step (the motor's own mechanical time constant is milliseconds against the step's
microseconds of electrical transient, and the rig's speed changes by its torque over the
servo-space inertia within the step), so each mode is a linear first-order equation
solved exactly, and the switching instants between the current loop's law and the
voltage limit are solved in closed form. The applied torque is the step-average one.

The position loop is the digital PID of rig.digital_control (encoder, seeded noise,
delay, zero-order hold), decoupled through the servo-space inertia M (computed torque):
its output is an acceleration command a per servo, and the current references are
i_ref = (M a + tau_ff) / (n k_t), clamped to the driver's peak current, with tau_ff the
gravity and trajectory-inertia torque the servo loop supplies from the rig's model. A
direct-drive motor has no gear to hide the rig's inertia behind: the servo-space
inertia's modes at home span 28x (8.8e-5 to 2.4e-3 kg m^2), and one PID on every servo
that keeps its margins on the lightest mode is too slow on the heaviest (no gains of
rig.control.digital_pid meet 45 deg and 6 dB at 1 kHz with one sample of delay). Through
M every mode is the same plant, so the gains are placed once
(:func:`position_loop_gains`). The command is evaluated at each control instant with the
inertia and feed-forward of that step.

Idealized: the controller's model of the rig (its inertia, gravity) is exact; the
current loop is ideal within the voltage limit (no PWM ripple, no current
sensor noise, no integrator windup); the phases are sinusoidal (no torque ripple, no
cogging); iron losses are folded into the rotor damping b; the winding's resistance does
not heat; the speed is constant within a physics step for the electrical solve.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numba
import numpy as np

from rig.actuators import DriveTelemetry, ServoDrive
from rig.control import PidGains, bandwidth_pid, refine_highest, sampled_pid_transfer_function
from rig.digital_control import DigitalSettings, SampledPid

__all__ = ["BLDCDrive", "BLDCMotor", "CurrentStep", "PositionLoopTuning", "current_step",
           "position_loop_gains"]

MAX_PHASES = 8
"""Most mode changes one step can hold (the law and the limit alternate at most twice)."""


@dataclass(frozen=True)
class BLDCMotor:
    """A brushless motor, its gear and its current-controlled driver (SI units).

    Parameters
    ----------
    resistance, inductance
        Terminal R (ohm) and L (H), phase to phase.
    torque_constant
        k_t, N m/A; the back-EMF constant k_e equals it (V s/rad).
    pole_pairs
        p: the electrical speed is p times the rotor's.
    rotor_inertia, rotor_damping
        J (kg m^2) and b (N m s/rad) at the motor shaft.
    supply_voltage
        V_s, the driver's DC bus, V.
    peak_current
        The driver's limit on the current reference, A.
    current_bandwidth_hz
        The current loop's bandwidth w_c / 2 pi, Hz.
    continuous_torque
        The motor's rated (thermal) continuous torque at the shaft, N m.
    gear_ratio
        n: the motor turns n times for one turn of the horn (1: direct drive).
    """

    resistance: float
    inductance: float
    torque_constant: float
    pole_pairs: int
    rotor_inertia: float
    rotor_damping: float
    supply_voltage: float
    peak_current: float
    current_bandwidth_hz: float
    continuous_torque: float
    gear_ratio: float = 1.0

    def __post_init__(self) -> None:
        for name in ("resistance", "inductance", "torque_constant", "supply_voltage",
                     "peak_current", "current_bandwidth_hz", "continuous_torque",
                     "gear_ratio"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"bldc: {name} must be > 0, got {value!r}")
        for name in ("rotor_inertia", "rotor_damping"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f"bldc: {name} must be >= 0, got {value!r}")
        if self.pole_pairs < 1:
            raise ValueError(f"bldc: pole_pairs must be >= 1, got {self.pole_pairs!r}")

    @property
    def back_emf_constant(self) -> float:
        """k_e = k_t, V s/rad (SI), at the motor shaft."""
        return self.torque_constant

    @property
    def current_bandwidth(self) -> float:
        """w_c, rad/s."""
        return 2.0 * math.pi * self.current_bandwidth_hz

    @property
    def reflected_inertia(self) -> float:
        """Rotor inertia at the horn, n^2 J, kg m^2."""
        return self.gear_ratio**2 * self.rotor_inertia

    @property
    def peak_torque(self) -> float:
        """Horn torque at the peak current, n k_t I_peak, N m."""
        return self.gear_ratio * self.torque_constant * self.peak_current

    @property
    def no_load_speed(self) -> float:
        """Horn speed at which the supply's current, (V_s - k_e n w) / R, reaches zero."""
        return self.supply_voltage / (self.back_emf_constant * self.gear_ratio)

    @property
    def corner_speed(self) -> float:
        """Horn speed up to which the supply can push the peak current, rad/s."""
        headroom = self.supply_voltage - self.resistance * self.peak_current
        return max(0.0, headroom) / (self.back_emf_constant * self.gear_ratio)

    @property
    def continuous_horn_torque(self) -> float:
        """The rated continuous torque at the horn, n T_c, N m."""
        return self.gear_ratio * self.continuous_torque

    def describe(self) -> dict[str, Any]:
        """The motor's figures for metrics.json (unit-suffixed keys)."""
        return {"supply_v": self.supply_voltage, "resistance_ohm": self.resistance,
                "inductance_h": self.inductance,
                "torque_constant_nm_per_a": self.torque_constant,
                "back_emf_constant_vs_per_rad": self.back_emf_constant,
                "pole_pairs": self.pole_pairs, "peak_current_a": self.peak_current,
                "current_bandwidth_hz": self.current_bandwidth_hz,
                "gear_ratio": self.gear_ratio, "peak_torque_nm": self.peak_torque,
                "no_load_speed_radps": self.no_load_speed}


@dataclass(frozen=True)
class PositionLoopTuning:
    """Gains of the position loop (in rad/s^2 per rad) and the margins they were chosen with."""

    gains: PidGains
    placed_bandwidth_hz: float
    phase_margin_deg: float
    gain_margin_db: float


def position_loop_gains(current_bandwidth: float, control_hz: float, delay_samples: int,
                        encoder_counts_per_rev: int, count_kick: float, *,
                        phase_margin_deg: float = 45.0, gain_margin_db: float = 6.0,
                        ) -> PositionLoopTuning:
    """Bandwidth placement of the position loop on the sampled, decoupled plant.

    Through the inertia (module docstring) every mode of the rig is the same plant from
    commanded to actual acceleration, w_c / (s + w_c) / s^2 (the current loop, then a
    double integrator), ZOH-sampled at ``control_hz`` with ``delay_samples`` of delay.
    Gains are rig.control.bandwidth_pid's for a unit inertia (Kp = w^2, Kd = 2 w, the
    integral's zero at 0.5 Hz, Tf = 1 / (10 w)), the derivative filter lengthened where
    one encoder count would move the command by more than ``count_kick`` (rad/s^2). The
    highest bandwidth (log grid from 1 Hz to control_hz / 4, then bisection) whose
    sampled loop is stable with ``phase_margin_deg`` and ``gain_margin_db`` (gain increase:
    a PID on a double integrator is only conditionally stable, so its gain-reduction
    margin is not counted) wins; ValueError if none does.
    """
    import warnings

    import control

    period = 1.0 / control_hz
    plant = control.c2d(control.tf([current_bandwidth], [1.0, current_bandwidth, 0.0, 0.0]),
                        period, "zoh")
    if delay_samples:
        plant = plant * control.tf([1.0], [1.0] + [0.0] * delay_samples, period)
    count = 2.0 * math.pi / encoder_counts_per_rev

    def tuned(bandwidth: float) -> PositionLoopTuning | None:
        gains = bandwidth_pid(1.0, 0.0, 1.0, bandwidth)
        if gains.kp * count >= count_kick:
            return None
        shortest = gains.kd * count / (count_kick - gains.kp * count) - period
        gains = PidGains(gains.kp, gains.ki, gains.kd,
                         max(gains.derivative_filter_s, shortest))
        loop = sampled_pid_transfer_function(gains, period) * plant
        if np.any(np.abs(control.poles(control.feedback(loop, 1))) >= 1.0):
            return None
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)
            margins, phases, *_ = control.stability_margins(loop, returnall=True)
        rising = [float(m) for m in np.atleast_1d(margins) if m > 1.0]
        gain_margin = 20.0 * math.log10(min(rising)) if rising else math.inf
        phase_margin = float(np.min(np.atleast_1d(phases))) if np.size(phases) else math.inf
        if phase_margin < phase_margin_deg or gain_margin < gain_margin_db:
            return None
        return PositionLoopTuning(gains, bandwidth, phase_margin, gain_margin)

    grid = np.geomspace(1.0, control_hz / 4.0, 10)
    found = [tuned(float(f)) for f in grid]
    working = [k for k, tuning in enumerate(found) if tuning is not None]
    if not working:
        raise ValueError(f"bldc: no position-loop gains meet {phase_margin_deg:g} deg and "
                         f"{gain_margin_db:g} dB at {control_hz:g} Hz")
    last = working[-1]
    return refine_highest(tuned, grid, last, found[last], iterations=6)


@dataclass(frozen=True)
class CurrentStep:
    """One servo's current over one step: its end, its average, the average voltage and
    the time spent at the voltage limit."""

    end_current: float
    mean_current: float
    mean_voltage: float
    limited_time: float


def current_step(motor: BLDCMotor, start_current: float, reference: float,
                 horn_speed: float, dt: float) -> CurrentStep:
    """The current loop over ``dt`` at constant horn speed (module docstring): exact for
    each mode and switching instant; the d-axis voltage that narrows the limit is taken
    at the step's start current, then, if the limit acted, at the mean of the start and
    that first end current (second order in the step's change of current)."""
    return CurrentStep(*_current_step(*_figures(motor), start_current, reference,
                                      horn_speed, dt))


def _figures(motor: BLDCMotor) -> tuple[float, ...]:
    """(R, L, w_c, k_e n, p n, V_s): what the compiled step needs of the motor."""
    return (motor.resistance, motor.inductance, motor.current_bandwidth,
            motor.back_emf_constant * motor.gear_ratio, motor.pole_pairs * motor.gear_ratio,
            motor.supply_voltage)


@numba.njit(cache=True)
def _current_step(r, inductance, wc, emf_per_rate, poles_per_rate, supply, start_current,
                  reference, horn_speed, dt):
    """:func:`current_step`, compiled: (end current, mean current, mean voltage, time at
    the limit)."""
    step = _current_phases(r, inductance, wc, emf_per_rate, poles_per_rate, supply,
                           start_current, reference, horn_speed, dt, start_current)
    if step[3] > 0.0 and horn_speed != 0.0:
        midpoint = 0.5 * (start_current + step[0])
        step = _current_phases(r, inductance, wc, emf_per_rate, poles_per_rate, supply,
                               start_current, reference, horn_speed, dt, midpoint)
    return step


@numba.njit(cache=True)
def _current_phases(r, inductance, wc, emf_per_rate, poles_per_rate, supply, start_current,
                    reference, horn_speed, dt, d_axis_current):
    """The step's phases, each the law or the limit, solved in closed form."""
    back_emf = emf_per_rate * horn_speed
    d_axis = poles_per_rate * horn_speed * inductance * d_axis_current
    limit = math.sqrt(max(0.0, supply * supply - d_axis * d_axis))
    # the law's voltage is linear in the current: u(i) = slope i + offset
    slope = r - inductance * wc
    offset = inductance * wc * reference + back_emf
    tolerance = 1e-12 * supply
    current, elapsed = start_current, 0.0
    charge = flux = limited = 0.0
    for phase in range(MAX_PHASES):
        remaining = dt - elapsed
        if remaining <= 0.0:
            break
        law = slope * current + offset
        mode = 0
        if law > limit + tolerance:
            mode = 1
        elif law < -limit - tolerance:
            mode = -1
        elif abs(law) >= limit - tolerance:  # on a bound: the law's drift decides
            drift = slope * (reference - current)  # du/dt / w_c under the law
            leaning = law if abs(law) > tolerance else drift
            side = 1 if leaning > 0.0 else -1
            if drift * side > 0.0:
                mode = side
        if mode == 0:
            target, rate = reference, wc
            first, second = limit, -limit
        else:
            target, rate = (mode * limit - back_emf) / r, r / inductance
            first = second = mode * limit
        duration = remaining
        if phase < MAX_PHASES - 1 and slope != 0.0 and current != target:
            for bound in (first, second):
                share = ((bound - offset) / slope - target) / (current - target)
                if 0.0 < share < 1.0:
                    duration = min(duration, -math.log(share) / rate)
        decay = math.exp(-rate * duration)
        integral = target * duration + (current - target) * (1.0 - decay) / rate
        charge += integral
        if mode == 0:
            flux += slope * integral + offset * duration
        else:
            flux += mode * limit * duration
            limited += duration
        current = target + (current - target) * decay
        elapsed += duration
    return current, charge / dt, flux / dt, limited


class BLDCDrive(ServoDrive):
    """Six brushless servos: a digital position loop, decoupled through the servo-space
    inertia, sets each current loop's reference (module docstring)."""

    kind = "bldc"
    controller = "digital"
    wants_feedforward = True  # gravity + the trajectory's inertia torque, from the model

    def __init__(self, dt: float, motor: BLDCMotor, tuning: PositionLoopTuning,
                 settings: DigitalSettings, acceleration_limit: float,
                 model: str | None = None) -> None:
        super().__init__(dt)
        self.motor = motor
        self._figures = _figures(motor)
        self.model = model
        self.tuning = tuning
        self.settings = settings
        self.acceleration_limit = acceleration_limit
        self.steps_per_period = settings.steps_per_period(1.0 / dt)
        self.pid = SampledPid(tuning.gains, settings, acceleration_limit)
        self.reset(np.zeros(6))

    def reset(self, angles: np.ndarray) -> None:
        super().reset(angles)
        self.pid.reset()
        self._acceleration = np.zeros(6)
        self._at_clamp = np.zeros(6, dtype=np.int64)
        self._reference = np.zeros(6)
        self._at_peak = np.zeros(6, dtype=bool)
        self._current = np.zeros(6)
        self.peak_current_steps = 0

    def torques(self, angles, rates, setpoint, setpoint_rate, feedforward=None):
        motor, n = self.motor, self.motor.gear_ratio
        if self.steps % self.steps_per_period == 0:
            self.pid.sample_into(setpoint, angles, self._acceleration, self._at_clamp)
            torque = self._mass_matrix @ self._acceleration
            if feedforward is not None:
                torque = torque + feedforward
            reference = torque / (n * motor.torque_constant)
            self._at_peak = np.abs(reference) > motor.peak_current
            self._reference = np.clip(reference, -motor.peak_current, motor.peak_current)
        self.steps += 1
        row = np.empty(24)
        limited = _six_current_steps(*self._figures, self._current, self._reference, rates,
                                     self.dt, row)
        self.limited_steps += limited | self._at_peak
        self.peak_current_steps += int(self._at_peak.sum())
        row[:6] = n * (motor.torque_constant * row[12:18] - motor.rotor_damping * n * rates)
        row[18:] = row[6:12] * row[12:18]
        self.telemetry = DriveTelemetry.of_row(row)
        return row[:6]

    def describe(self) -> dict[str, Any]:
        gains, settings, tuning = self.tuning.gains, self.settings, self.tuning
        model = {"model": self.model} if self.model else {}
        return {**super().describe(), **model, "gains": "tuned",
                "pid": {"kp": gains.kp, "ki": gains.ki, "kd": gains.kd,
                        "derivative_filter_s": gains.derivative_filter_s,
                        "units": "rad/s^2 per rad (times the servo-space inertia)"},
                "placed_bandwidth_hz": tuning.placed_bandwidth_hz,
                "phase_margin_deg": tuning.phase_margin_deg,
                "gain_margin_db": tuning.gain_margin_db,
                "control_hz": settings.control_hz, "delay_samples": settings.delay_samples,
                "encoder_counts_per_rev": settings.encoder_counts_per_rev,
                "acceleration_limit_radps2": self.acceleration_limit,
                "peak_current_share": float(self.peak_current_steps / max(1, 6 * self.steps)),
                **self.motor.describe()}


@numba.njit(cache=True)
def _six_current_steps(r, inductance, wc, emf_per_rate, poles_per_rate, supply, current,
                       reference, rates, dt, row):
    """The six servos' current steps: ``current`` (6,) advanced in place, the mean voltage
    and current written to row[6:12] and row[12:18]; whether each met the limit."""
    limited = np.zeros(6, dtype=np.bool_)
    for servo in range(6):
        end, mean_current, mean_voltage, at_limit = _current_step(
            r, inductance, wc, emf_per_rate, poles_per_rate, supply, current[servo],
            reference[servo], rates[servo], dt)
        current[servo] = end
        row[6 + servo], row[12 + servo] = mean_voltage, mean_current
        limited[servo] = at_limit > 0.0
    return limited
