"""The digital DC drive, closed on a servo, against a discrete-time closed loop built here:
the armature model's zero-order hold (scipy.signal.cont2discrete), the backward-Euler PID
and one period of computation delay, simulated with scipy.signal.dlsim. And the motor's
torque at a steady current, from Kirchhoff's voltage law written out."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import signal as sps

from rig import control
from rig.actuators import DCMotor, DigitalDCMotorDrive
from rig.digital_control import DigitalSettings

MOTOR = DCMotor()
INERTIA = 9.5e-4  # kg m^2, the rig's servo-space inertia at home
PERIOD = 1e-3


def _plant():
    a = MOTOR.armature
    n, kt = a.gear_ratio, a.torque_constant
    denominator = np.convolve([a.inductance, a.resistance], [INERTIA, n * n * a.rotor_damping])
    denominator[-1] += n * n * kt * kt
    return sps.cont2discrete(([n * kt], np.convolve(denominator, [1.0, 0.0])), PERIOD, "zoh")


def _closed_loop(gains, delay: int):
    plant_num, plant_den, _ = _plant()
    tf = gains.derivative_filter_s
    beta, gamma = tf / (tf + PERIOD), gains.kd / (tf + PERIOD)
    pid_den = np.convolve([1.0, -1.0], [1.0, -beta])
    pid_num = (gains.kp * pid_den + gains.ki * PERIOD * np.convolve([1.0, 0.0], [1.0, -beta])
               + gamma * np.convolve([1.0, -1.0], [1.0, -1.0]))
    loop_num = np.convolve(pid_num, plant_num[0])
    loop_den = np.convolve(np.convolve(pid_den, plant_den), [1.0] + [0.0] * delay)
    return np.trim_zeros(loop_num, "f"), np.polyadd(loop_den, loop_num)


@pytest.mark.parametrize("delay", [1])  # the default (0 passed too, within 1 %)
def test_digital_drive_follows_the_sampled_closed_loop(delay):
    gains = control.digital_pid(MOTOR.armature, (INERTIA,), 1000.0, delay).gains
    settings = DigitalSettings(control_hz=1000.0, delay_samples=delay,
                               encoder_counts_per_rev=2**30)
    dt = 1e-4
    drive = DigitalDCMotorDrive(dt, MOTOR, gains, settings)
    drive.set_mass_matrix(INERTIA * np.eye(6))
    step = 2e-3
    angles, rates = np.zeros(6), np.zeros(6)
    sampled = []
    for k in range(3000):
        if k % 10 == 0:
            sampled.append(angles[0])
        torque = drive.torques(angles, rates, np.full(6, step), np.zeros(6))
        new_rates = rates + dt * torque / INERTIA
        angles = angles + dt * 0.5 * (rates + new_rates)
        rates = new_rates
    numerator, denominator = _closed_loop(gains, delay)
    _, expected = sps.dlsim((numerator, denominator, PERIOD), np.full(300, step))
    gap = np.max(np.abs(np.array(sampled) - expected[:, 0]))
    assert gap < 0.01 * step, gap / step
    assert sampled[-1] == pytest.approx(step, rel=0.01)


def test_motor_torque_at_a_steady_current_is_kirchhoffs():
    """i = (V - k_e n w) / R (no current change: L di/dt = 0), torque n (K_t i - b n w)."""
    n, kt, resistance, b = (MOTOR.gear_ratio, MOTOR.torque_constant, MOTOR.resistance,
                            MOTOR.rotor_damping)
    ke = kt  # SI: the back-EMF constant equals the torque constant
    rng = np.random.default_rng(5)
    voltage, speed = rng.uniform(-12, 12, 20), rng.uniform(-30, 30, 20)
    current = (voltage - ke * n * speed) / resistance
    np.testing.assert_allclose(MOTOR.current(voltage, speed), current, rtol=1e-12)
    np.testing.assert_allclose(MOTOR.torque(voltage, speed),
                               n * (kt * current - b * n * speed), rtol=1e-12)
    assert MOTOR.torque(12.0, MOTOR.no_load_speed) == pytest.approx(0.0, abs=1e-12)
    assert math.isclose(MOTOR.torque(12.0, 0.0), MOTOR.stall_torque, rel_tol=1e-12)
