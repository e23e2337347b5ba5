"""PID gains, the linearized servo model and Ziegler-Nichols tuning (python-control).

The paper drives each servo with a PID whose output is the motor voltage (Table 2:
Kp 20, Ki 4, Kd 8) and tuned it with the Ziegler-Nichols method [39]. Here the
linearized plant of one servo is the motor driving the load inertia it sees at home,

    Delta(s) / V(s) = k_m e^(-s T) / (s (J s + c)),

with k_m = n K_t / R_a, c = n^2 (K_t k_e / R_a + b), J the servo-space inertia (diagonal
at home, plus the reflected rotor inertia) and T the controller's sample time (a
one-step computation delay, Pade-approximated). Without that delay the plant's phase
never reaches -180 deg and the ultimate gain would be infinite.

The digital controller (rig.digital_control) is tuned on the sampled plant instead: the
motor's full R-L-J transfer function, discretized with a zero-order hold at the control
period, times z^-d for d samples of computation delay, under the sampled PID exactly as
it runs (:func:`digital_pid`).
"""

from __future__ import annotations

import functools
import math
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, TypeVar

import numpy as np

from rig.electromechanics import ArmatureParameters

T = TypeVar("T")

if TYPE_CHECKING:  # python-control (which imports matplotlib) is imported where it is used
    import control

__all__ = [
    "PAPER_PID",
    "DigitalTuning",
    "PidGains",
    "ZieglerNichols",
    "bandwidth_pid",
    "closed_loop",
    "closed_loop_bandwidth_hz",
    "digital_pid",
    "linearized_servo_plant",
    "pid_transfer_function",
    "sampled_pid_transfer_function",
    "sampled_servo_plant",
    "ziegler_nichols",
]


@dataclass(frozen=True)
class PidGains:
    """Gains of a PID whose output is the motor voltage.

    Parameters
    ----------
    kp, ki, kd
        V/rad, V/(rad s), V s/rad.
    derivative_filter_s
        Time constant Tf of the derivative's first-order filter, s; 0.01 s is the
        filter coefficient N = 100 1/s that Simulink's PID block uses by default (the
        paper's controller ran in Simulink).
    """

    kp: float
    ki: float
    kd: float
    derivative_filter_s: float = 0.01

    def __post_init__(self) -> None:
        for name in ("kp", "ki", "kd", "derivative_filter_s"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f"pid: {name} must be >= 0, got {value!r}")


PAPER_PID = PidGains(kp=20.0, ki=4.0, kd=8.0)


@dataclass(frozen=True)
class ZieglerNichols:
    """Result of the closed-loop Ziegler-Nichols rule."""

    gains: PidGains
    ultimate_gain: float  # V/rad: P gain at which the loop oscillates
    ultimate_period_s: float


def linearized_servo_plant(
    torque_per_volt: float,
    damping: float,
    inertia: float,
    sample_time: float,
    pade_order: int = 3,
) -> control.TransferFunction:
    """Voltage to servo angle of one servo at home (module docstring)."""
    import control

    plant = control.tf([torque_per_volt], [inertia, damping, 0.0])
    if sample_time <= 0.0:
        return plant
    numerator, denominator = control.pade(sample_time, pade_order)
    return plant * control.tf(numerator, denominator)


def pid_transfer_function(gains: PidGains) -> control.TransferFunction:
    """C(s) = Kp + Ki / s + Kd s / (Tf s + 1)."""
    import control

    s = control.tf("s")
    return gains.kp + gains.ki / s + gains.kd * s / (gains.derivative_filter_s * s + 1.0)


def closed_loop(
    plant: control.TransferFunction, gains: PidGains
) -> control.TransferFunction:
    """Setpoint to angle with unity feedback."""
    import control

    return control.feedback(pid_transfer_function(gains) * plant, 1)


def closed_loop_bandwidth_hz(plant: control.TransferFunction, gains: PidGains) -> float:
    """-3 dB bandwidth of the closed loop, Hz (NaN when the loop is unstable)."""
    import control

    loop = closed_loop(plant, gains)
    if np.any(np.real(control.poles(loop)) >= 0.0):
        return math.nan
    return float(control.bandwidth(loop)) / (2.0 * math.pi)


def bandwidth_pid(
    torque_per_volt: float, damping: float, inertia: float, bandwidth_hz: float,
    damping_ratio: float = 1.0,
) -> PidGains:
    """PID gains that place the servo's closed loop at ``bandwidth_hz`` (pole placement).

    With the plant k_m / (s (J s + c)), a PD gives J s^2 + (c + k_m Kd) s + k_m Kp: a
    natural frequency w = 2 pi f and damping ratio zeta need Kp = J w^2 / k_m and
    Kd = (2 zeta w J - c) / k_m. The integral, Ki = Kp 2 pi 0.5 Hz, removes what static
    error the feed-forward leaves, with its zero below the tremor band (a zero at w / 10
    would sit at 4 Hz for a 40 Hz loop and lag the tremor); the derivative filter is
    Tf = 1 / (10 w).
    """
    omega = 2.0 * math.pi * bandwidth_hz
    kp = inertia * omega * omega / torque_per_volt
    kd = max(0.0, (2.0 * damping_ratio * omega * inertia - damping) / torque_per_volt)
    return PidGains(kp=kp, ki=kp * 2.0 * math.pi * 0.5, kd=kd,
                    derivative_filter_s=1.0 / (10 * omega))


def ziegler_nichols(
    plant: control.TransferFunction, derivative_filter_s: float | None = None
) -> ZieglerNichols:
    """Classic closed-loop Ziegler-Nichols PID: Kp = 0.6 Ku, Ti = Tu / 2, Td = Tu / 8.

    Ku is the gain margin of the plant under pure P control and Tu = 2 pi / w180 its
    phase-crossover period (python-control ``stability_margins``). The derivative filter
    defaults to Tf = Td / 10 (filter coefficient N = 10, within the usual 8-20).
    """
    import control

    gain_margin, _, _, phase_crossover, _, _ = control.stability_margins(plant)
    if not (np.isfinite(gain_margin) and np.isfinite(phase_crossover) and phase_crossover > 0):
        raise ValueError("Ziegler-Nichols needs a plant whose phase crosses -180 deg")
    ultimate_period = 2.0 * math.pi / float(phase_crossover)
    kp = 0.6 * float(gain_margin)
    derivative_time = ultimate_period / 8.0
    gains = PidGains(
        kp=kp,
        ki=kp / (ultimate_period / 2.0),
        kd=kp * derivative_time,
        derivative_filter_s=(
            derivative_time / 10.0 if derivative_filter_s is None else derivative_filter_s
        ),
    )
    return ZieglerNichols(gains, float(gain_margin), ultimate_period)


@dataclass(frozen=True)
class DigitalTuning:
    """Gains of the sampled PID and the margins they were chosen with."""

    gains: PidGains
    placed_bandwidth_hz: float  # the bandwidth the gains were placed for (bandwidth_pid)
    phase_margin_deg: float
    gain_margin_db: float
    count_kick_v: float  # voltage step one encoder count causes (proportional + derivative)


def sampled_servo_plant(
    armature: ArmatureParameters, inertia: float, period: float, delay_samples: int
) -> control.TransferFunction:
    """Voltage to angle of one servo, as the digital controller sees it (module docstring).

    Continuous plant n K_t / (s ((L s + R)(J s + n^2 b) + n^2 K_t k_e)), ZOH-discretized at
    ``period``, times z^-delay_samples; ``inertia`` J is the load plus reflected rotor.
    """
    import control

    a = armature
    n, kt = a.gear_ratio, a.torque_constant
    damping = n * n * a.rotor_damping
    denominator = np.polymul([a.inductance, a.resistance], [inertia, damping])
    denominator = np.polyadd(denominator, [n * n * kt * kt])
    plant = control.tf([n * kt], np.polymul(denominator, [1.0, 0.0]))
    sampled = control.c2d(plant, period, "zoh")
    if delay_samples:
        sampled = sampled * control.tf([1.0], [1.0] + [0.0] * delay_samples, period)
    return sampled


def sampled_pid_transfer_function(gains: PidGains, period: float) -> control.TransferFunction:
    """C(z) of rig.digital_control's PID: Kp + Ki T z/(z - 1) + gamma (z - 1)/(z - beta),
    beta = Tf/(Tf + T), gamma = Kd/(Tf + T) (backward-Euler derivative filter)."""
    import control

    z = control.tf([1.0, 0.0], [1.0], period)
    tf = gains.derivative_filter_s
    beta, gamma = tf / (tf + period), gains.kd / (tf + period)
    return gains.kp + gains.ki * period * z / (z - 1) + gamma * (z - 1) / (z - beta)


@functools.lru_cache(maxsize=64)
def digital_pid(
    armature: ArmatureParameters, inertias: tuple[float, ...], control_hz: float,
    delay_samples: int, encoder_counts_per_rev: int = 4096, *,
    phase_margin_deg: float = 45.0, gain_margin_db: float = 6.0,
    count_kick_share: float = 0.1,
) -> DigitalTuning:
    """Default gains of the digital controller: bandwidth placement on the sampled plant.

    ``inertias`` are the servo-space inertia's eigenvalues at home (kg m^2, reflected rotor
    included): the same PID on every servo acts on each of the inertia's modes as on one
    servo of that inertia, so the gains are placed on their mean and the margins must
    hold on the lightest and the heaviest mode.

    Gains are placed with :func:`bandwidth_pid` (quasi-static motor) for a bandwidth f,
    their derivative filter lengthened where needed so that one encoder count moves the
    voltage by at most ``count_kick_share`` of the supply (the sensor's resolution must
    not chatter the drive). The highest f, between 1 Hz and a quarter of ``control_hz``,
    whose sampled loop (python-control: closed-loop poles, ``stability_margins``) is stable
    with at least ``phase_margin_deg`` and ``gain_margin_db`` wins; it is found on a
    coarse log grid, then by bisection between the last grid point that works and the
    next.

    Raises
    ------
    ValueError
        If no bandwidth of the grid meets the margins.
    """
    import control

    a = armature
    period = 1.0 / control_hz
    torque_per_volt = a.gear_ratio * a.torque_constant / a.resistance
    damping = a.gear_ratio**2 * (a.torque_constant**2 / a.resistance + a.rotor_damping)
    inertia = float(np.mean(inertias))
    plants = [sampled_servo_plant(a, mode, period, delay_samples)
              for mode in (min(inertias), max(inertias))]
    count = 2.0 * math.pi / encoder_counts_per_rev
    allowed_kick = count_kick_share * a.supply_voltage

    def tuned(bandwidth: float) -> DigitalTuning | None:
        gains = bandwidth_pid(torque_per_volt, damping, inertia, bandwidth)
        proportional_kick = gains.kp * count
        if proportional_kick >= allowed_kick:
            return None
        # Kp q + Kd q / (Tf + T) <= allowed: the shortest filter that keeps the kick
        shortest = gains.kd * count / (allowed_kick - proportional_kick) - period
        gains = PidGains(float(gains.kp), float(gains.ki), float(gains.kd),
                         float(max(gains.derivative_filter_s, shortest)))
        worst_phase, worst_gain = math.inf, math.inf
        for plant in plants:
            loop = sampled_pid_transfer_function(gains, period) * plant
            if np.any(np.abs(control.poles(control.feedback(loop, 1))) >= 1.0):
                return None
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", UserWarning)  # its 'frd' fallback notice
                gain_margin, phase_margin, *_ = control.stability_margins(loop)
            worst_phase = min(worst_phase, float(phase_margin))
            worst_gain = min(worst_gain, 20.0 * math.log10(gain_margin))
        if worst_phase < phase_margin_deg or worst_gain < gain_margin_db:
            return None
        kick = (gains.kp + gains.kd / (gains.derivative_filter_s + period)) * count
        return DigitalTuning(gains, bandwidth, worst_phase, worst_gain, float(kick))

    # the lowest bandwidths can fail too (an integral zero close to crossover): start the
    # bisection at the first of a coarse grid that works
    grid = np.geomspace(1.0, control_hz / 4.0, 8)
    start, best = 0, tuned(float(grid[0]))
    while best is None and start + 1 < grid.size:
        start += 1
        best = tuned(float(grid[start]))
    if best is None:
        raise ValueError(f"digital_pid: no gains meet {phase_margin_deg:g} deg and "
                         f"{gain_margin_db:g} dB at {control_hz:g} Hz with {delay_samples} "
                         "samples of delay")
    while start + 1 < grid.size:  # move the bracket up while the grid still works
        found = tuned(float(grid[start + 1]))
        if found is None:
            break
        start, best = start + 1, found
    return refine_highest(tuned, grid, start, best, iterations=7)


def refine_highest(tuned: Callable[[float], T | None], grid: np.ndarray, index: int, best: T,
                   iterations: int) -> T:
    """Bisect in log frequency between ``grid[index]``, whose tuning ``best`` works, and
    the next grid point for the highest frequency whose ``tuned(f)`` is not None;
    ``iterations`` halvings (none past the grid's end). Returns the best tuning found."""
    low = math.log(grid[index])
    high = math.log(grid[index + 1]) if index + 1 < grid.size else low
    for _ in range(iterations if high > low else 0):
        middle = 0.5 * (low + high)
        found = tuned(math.exp(middle))
        if found is None:
            high = middle
        else:
            best, low = found, middle
    return best
