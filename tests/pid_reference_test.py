"""The servo PIDs against transfer functions written out here, and anti-windup under
saturation (issue 22: the controllers were only ever compared with each other).

References, none from rig.control's own transfer functions:

- C(s) = Kp + Ki/s + Kd s/(Tf s + 1) evaluated at s = j omega by hand;
- its backward-Euler discretization C(z) = Kp + Ki T z/(z - 1) + Kd (1 - z^-1)/(Tf + T -
  Tf z^-1) at z = e^(j omega T), also by hand;
- the continuous closed loop of C(s) with the servo k_m / (s (J s + c)), by
  scipy.signal.lsim on polynomials multiplied out here;
- conditional integration by its definition: the integral does not move while the
  output sits at the supply in the error's direction.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import signal as sps

from rig import control
from rig.actuators import DCMotor, DCMotorDrive
from rig.control import PAPER_PID, PidGains
from rig.digital_control import DigitalSettings, SampledPid

GAINS = PidGains(kp=20.0, ki=4.0, kd=8.0, derivative_filter_s=0.01)  # the paper's, Table 2
FINE = 2**30  # encoder counts per revolution: quantization far below every signal here


def continuous_pid(gains: PidGains, omega: float) -> complex:
    s = 1j * omega
    return gains.kp + gains.ki / s + gains.kd * s / (gains.derivative_filter_s * s + 1.0)


def backward_euler_pid(gains: PidGains, omega: float, period: float) -> complex:
    z = np.exp(1j * omega * period)
    tf = gains.derivative_filter_s
    return (gains.kp + gains.ki * period * z / (z - 1.0)
            + gains.kd * (1.0 - 1.0 / z) / (tf + period - tf / z))


def _sine_fit(t: np.ndarray, values: np.ndarray, omega: float) -> complex:
    """Complex amplitude of the omega line in values (a constant fitted with it)."""
    design = np.column_stack([np.sin(omega * t), np.cos(omega * t), np.ones_like(t)])
    (a, b, _), *_ = np.linalg.lstsq(design, values, rcond=None)
    return complex(a, b)  # a sin + b cos = Im((a + j b) e^(j omega t))


def _sampled_pid(gains=GAINS, control_hz=1000.0, supply=1e9, **settings) -> SampledPid:
    return SampledPid(gains, DigitalSettings(control_hz=control_hz, delay_samples=0,
                                             encoder_counts_per_rev=FINE, **settings), supply)


@pytest.mark.parametrize("frequency_hz", [2.0, 5.0, 12.0, 40.0])
def test_sampled_pid_has_the_backward_euler_response_of_the_continuous_pid(frequency_hz):
    """The command for a sine error: exactly C(z) at z = e^(j omega T), and within omega T
    (relative) of the continuous C(j omega): 1.3 % at 2 Hz, 25 % of the gap at 40 Hz."""
    pid = _sampled_pid()
    period = pid.settings.period
    omega = 2 * math.pi * frequency_hz
    t = np.arange(4000) * period
    error = 1e-3 * np.sin(omega * t)
    commands = np.array([pid.sample(np.full(6, e), np.zeros(6))[0] for e in error])
    settled = t > 1.0  # the derivative filter's transient (Tf = 10 ms) long gone
    measured = _sine_fit(t[settled], commands[settled], omega) / 1e-3
    assert measured == pytest.approx(backward_euler_pid(GAINS, omega, period), rel=1e-6)
    analog = continuous_pid(GAINS, omega)
    assert abs(measured - analog) <= omega * period * abs(analog)


def test_sampled_pid_transfer_function_is_the_backward_euler_form():
    """rig.control's C(z) (used for the digital tuning) against the one written above."""
    import control as ct

    period = 1e-3
    model = control.sampled_pid_transfer_function(GAINS, period)
    for frequency_hz in (1.0, 5.0, 30.0, 200.0):
        omega = 2 * math.pi * frequency_hz
        value = complex(ct.evalfr(model, np.exp(1j * omega * period)))
        assert value == pytest.approx(backward_euler_pid(GAINS, omega, period), rel=1e-9)
    continuous = control.pid_transfer_function(GAINS)
    for omega in (0.5, 30.0, 900.0):
        assert complex(ct.evalfr(continuous, 1j * omega)) == pytest.approx(
            continuous_pid(GAINS, omega), rel=1e-12)


def test_sampled_pid_proportional_integral_and_derivative_parts_apart():
    """Each gain alone on a unit error step: Kp; Ki T k; Kd/(Tf+T) (Tf/(Tf+T))^k."""
    period = 1e-3
    for gains, expected in [
        (PidGains(3.0, 0.0, 0.0), lambda k: 3.0 * np.ones_like(k)),
        (PidGains(0.0, 5.0, 0.0), lambda k: 5.0 * period * (k + 1)),
        (PidGains(0.0, 0.0, 2.0, 0.004),
         lambda k: 2.0 / (0.004 + period) * (0.004 / (0.004 + period)) ** k),
    ]:
        pid = _sampled_pid(gains)
        k = np.arange(50, dtype=float)
        commands = np.array([pid.sample(np.full(6, 1.0), np.zeros(6)) for _ in k])
        np.testing.assert_allclose(commands, np.repeat(expected(k)[:, None], 6, axis=1),
                                   rtol=1e-12, atol=1e-12)


def test_sampled_pid_holds_its_integral_while_clamped_at_the_supply():
    """Conditional anti-windup: a blocked horn 1 rad short of its setpoint clamps the
    command at 12 V (Kp e = 20 V); only the first sample (previous command 0 V) integrates.
    When the error reverses the integral moves again, and the command leaves the supply
    within one sample of the derivative kick's decay instead of unwinding 2 s of error."""
    pid = _sampled_pid(supply=12.0)
    period = pid.settings.period
    for _ in range(2000):
        command = pid.sample(np.full(6, 1.0), np.zeros(6))
    assert command == pytest.approx(np.full(6, 12.0))
    assert pid.clamped_commands.tolist() == [2000] * 6
    integral = pid._state[6:12]
    np.testing.assert_allclose(integral, period * 1.0, rtol=1e-12)
    # with windup the integral would be 2000 T 1 = 2 rad s: 8 V left at zero error
    settle = [pid.sample(np.full(6, 0.0), np.zeros(6))[0] for _ in range(200)]
    assert settle[-1] == pytest.approx(GAINS.ki * period, abs=1e-5)  # kick decayed to 4 uV
    # an error against the clamp's direction integrates at once
    pid.sample(np.full(6, -0.001), np.zeros(6))
    np.testing.assert_allclose(pid._state[6:12], period * (1.0 - 0.001), rtol=1e-9)


def _servo_inertia() -> float:
    from rig import dynamics
    from rig.geometry import PlatformGeometry

    mass = dynamics.servo_mass_matrix(PlatformGeometry(), np.zeros(6), np.zeros(6),
                                      DCMotor().reflected_inertia)
    return float(np.mean(np.diag(mass)))


def _closed_loop_error(dt: float, step: float = 2e-3, duration: float = 0.3) -> float:
    """Largest gap, as a share of the step, between the continuous DC drive closed on six
    uncoupled servos of inertia J (M = J I) and lsim of C P / (1 + C P) with
    P = k_m / (s (J s + c)), multiplied out by hand."""
    motor = DCMotor()
    inertia = _servo_inertia()
    drive = DCMotorDrive(dt, motor)
    drive.set_mass_matrix(inertia * np.eye(6))
    angles, rates = np.zeros(6), np.zeros(6)
    setpoint = np.full(6, step)
    count = round(duration / dt)
    history = np.empty(count)
    for k in range(count):
        torque = drive.torques(angles, rates, setpoint, np.zeros(6))
        new_rates = rates + dt * torque / inertia
        angles = angles + dt * 0.5 * (rates + new_rates)
        rates = new_rates
        history[k] = angles[0]
    km, c, tf = motor.torque_per_volt, motor.output_damping, GAINS.derivative_filter_s
    kp, ki, kd = GAINS.kp, GAINS.ki, GAINS.kd
    # C(s) = ((kp Tf + kd) s^2 + (kp + ki Tf) s + ki) / (s (Tf s + 1))
    open_num = km * np.array([kp * tf + kd, kp + ki * tf, ki])
    open_den = np.polymul([tf, 1.0, 0.0], [inertia, c, 0.0])
    closed = sps.lti(open_num, np.polyadd(open_den, open_num))
    t = dt * np.arange(1, count + 1)
    _, expected, _ = sps.lsim(closed, np.full(count, step), t)
    assert history[-1] == pytest.approx(expected[-1], rel=0.01)
    return float(np.max(np.abs(history - expected)) / step)


def test_continuous_drive_converges_to_the_continuous_closed_loop():
    """A 2 mrad setpoint step. The drive discretizes the derivative by backward Euler at
    the physics step, so it differs from the continuous loop by O(dt) (measured: 30 % of
    the step at 1 ms, near the overshoot at 9 ms; 3.7 % at 0.1 ms; 0.7 % at 20 us): within
    1.5 % at 20 us, and the gap shrinks with dt as a first-order method's does (a wrong
    gain, sign or filter constant leaves a gap that does not)."""
    coarse, fine = _closed_loop_error(1e-4), _closed_loop_error(2e-5)
    assert fine < 0.015
    assert 3.5 < coarse / fine < 6.5


def test_continuous_drive_holds_its_integral_while_limited():
    """The continuous drive against a blocked horn, 0.5 rad short at a 6 V supply: its
    integral stays at the first step's dt e (conditional integration), so once the error
    is gone the voltage falls to Ki dt e, not to the 2 V a wound-up integral would hold."""
    dt = 1e-3
    drive = DCMotorDrive(dt, DCMotor(supply_voltage=6.0))
    drive.set_mass_matrix(_servo_inertia() * np.eye(6))
    for _ in range(1000):
        drive.torques(np.zeros(6), np.zeros(6), np.full(6, 0.5), np.zeros(6))
        assert drive.telemetry.voltage == pytest.approx(np.full(6, 6.0))
    np.testing.assert_allclose(drive._pid[6:12], dt * 0.5, rtol=1e-12)
    for _ in range(300):  # error gone; the derivative kick decays (Tf = 10 ms)
        drive.torques(np.zeros(6), np.zeros(6), np.zeros(6), np.zeros(6))
    # (the step's mean voltage; the horn the drive's step sets moving lowers it by 7 %)
    assert drive.telemetry.voltage == pytest.approx(np.full(6, PAPER_PID.ki * dt * 0.5),
                                                    rel=0.1)
