"""rig.control's plants, placements and tunings against references built here with
numpy/scipy polynomials (scipy.signal.cont2discrete for the zero-order hold), not
python-control: what each function promises in its docstring, checked from outside."""

from __future__ import annotations

import math

import control as ct
import numpy as np
import pytest
from scipy import signal as sps

from rig import control
from rig.actuators import DCMotor
from rig.control import PidGains

MOTOR = DCMotor()
INERTIA = 9.5e-4  # kg m^2: the rig's servo-space inertia at home, reflected rotor included


def _response(model, points):
    return np.array([complex(ct.evalfr(model, point)) for point in points])


def _armature_plant():
    """n Kt / (s ((L s + R)(J s + n^2 b) + n^2 Kt^2)), multiplied out here."""
    a = MOTOR.armature
    n, kt = a.gear_ratio, a.torque_constant
    electrical = np.array([a.inductance, a.resistance])
    mechanical = np.array([INERTIA, n * n * a.rotor_damping])
    denominator = np.convolve(electrical, mechanical)
    denominator[-1] += n * n * kt * kt
    return np.array([n * kt]), np.convolve(denominator, [1.0, 0.0])


def test_linearized_plant_is_km_over_s_js_plus_c():
    plant = control.linearized_servo_plant(0.2, 0.04, 1e-3, 0.0)
    omega = np.array([0.3, 5.0, 200.0])
    expected = 0.2 / (1j * omega * (1e-3 * 1j * omega + 0.04))
    np.testing.assert_allclose(_response(plant, 1j * omega), expected, rtol=1e-12)


@pytest.mark.parametrize("delay_samples", [0, 1, 2])
def test_sampled_plant_is_the_zero_order_hold_of_the_armature_model(delay_samples):
    period = 1e-3
    plant = control.sampled_servo_plant(MOTOR.armature, INERTIA, period, delay_samples)
    assert plant.dt == period
    numerator, denominator = _armature_plant()
    discrete_num, discrete_den, _ = sps.cont2discrete((numerator, denominator), period, "zoh")
    z = np.exp(1j * 2 * math.pi * np.array([0.7, 5.0, 40.0, 200.0]) * period)
    expected = np.polyval(discrete_num[0], z) / np.polyval(discrete_den, z) / z**delay_samples
    np.testing.assert_allclose(_response(plant, z), expected, rtol=1e-6)


def test_sampled_pid_is_a_discrete_model_of_the_control_period():
    assert control.sampled_pid_transfer_function(PidGains(1.0, 1.0, 1.0), 2e-3).dt == 2e-3


@pytest.mark.parametrize("damping_ratio", [0.7, 1.0])
def test_bandwidth_pid_places_the_pd_loop_at_its_frequency_and_damping(damping_ratio):
    """Roots of J s^2 + (c + k_m Kd) s + k_m Kp: natural frequency 2 pi f, the asked
    damping; the integral's zero at 0.5 Hz and the derivative filter's pole at 10 w."""
    km, c, f = MOTOR.torque_per_volt, MOTOR.output_damping, 30.0
    gains = control.bandwidth_pid(km, c, INERTIA, f, damping_ratio)
    roots = np.roots([INERTIA, c + km * gains.kd, km * gains.kp])
    omega = 2 * math.pi * f
    assert np.abs(roots) == pytest.approx([omega, omega], rel=1e-6)  # a double root at 1
    assert -roots.real.mean() / omega == pytest.approx(damping_ratio, rel=1e-6)
    assert gains.ki / gains.kp == pytest.approx(2 * math.pi * 0.5)
    assert 1.0 / gains.derivative_filter_s == pytest.approx(10 * omega)
    # a motor damped beyond the asked ratio needs no derivative at all
    assert control.bandwidth_pid(km, 10.0, INERTIA, f).kd == 0.0


def test_closed_loop_bandwidth_is_the_minus_3_db_frequency_in_hz():
    km, c = MOTOR.torque_per_volt, MOTOR.output_damping
    gains = PidGains(20.0, 4.0, 8.0)
    plant = control.linearized_servo_plant(km, c, INERTIA, 0.0)
    found = control.closed_loop_bandwidth_hz(plant, gains)
    tf = gains.derivative_filter_s
    open_num = km * np.array([gains.kp * tf + gains.kd, gains.kp + gains.ki * tf, gains.ki])
    open_den = np.convolve([tf, 1.0, 0.0], [INERTIA, c, 0.0])
    closed_den = np.polyadd(open_den, open_num)
    _, magnitude = sps.freqs(open_num, closed_den, worN=[2 * math.pi * found])
    assert 20 * math.log10(abs(magnitude[0])) == pytest.approx(-3.0, abs=0.01)
    # an unstable loop has no bandwidth
    unstable = control.linearized_servo_plant(km, c, INERTIA, 1e-3)
    assert math.isnan(control.closed_loop_bandwidth_hz(unstable, gains))


def test_ziegler_nichols_filter_defaults_to_a_tenth_of_the_derivative_time():
    plant = control.linearized_servo_plant(MOTOR.torque_per_volt, MOTOR.output_damping,
                                           INERTIA, 1e-3)
    tuned = control.ziegler_nichols(plant)
    assert tuned.gains.derivative_filter_s == pytest.approx(tuned.ultimate_period_s / 80.0)
    assert control.ziegler_nichols(plant, 0.002).gains.derivative_filter_s == 0.002
    with pytest.raises(ValueError, match="phase crosses -180"):
        control.ziegler_nichols(control.linearized_servo_plant(0.2, 0.04, 1e-3, 0.0))


def test_digital_pid_meets_its_margins_on_the_sampled_loop():
    """The tuning's promises checked without python-control: the loop C(z) P(z) (the
    backward-Euler PID and the ZOH plant, both built here) is stable, has >= 45 deg of
    phase margin and >= 6 dB of gain margin, and one encoder count kicks <= 1.2 V."""
    period, delay = 1e-3, 1
    tuning = control.digital_pid(MOTOR.armature, (INERTIA,), 1000.0, delay)
    gains = tuning.gains
    numerator, denominator = _armature_plant()
    plant_num, plant_den, _ = sps.cont2discrete((numerator, denominator), period, "zoh")
    tf = gains.derivative_filter_s
    beta, gamma = tf / (tf + period), gains.kd / (tf + period)
    # C(z) over the common denominator (z - 1)(z - beta)
    pid_den = np.convolve([1.0, -1.0], [1.0, -beta])
    pid_num = (gains.kp * pid_den + gains.ki * period * np.convolve([1.0, 0.0], [1.0, -beta])
               + gamma * np.convolve([1.0, -1.0], [1.0, -1.0]))
    loop_num = np.convolve(pid_num, plant_num[0])
    loop_den = np.convolve(np.convolve(pid_den, plant_den), [1.0] + [0.0] * delay)
    characteristic = np.polyadd(loop_den, loop_num)
    assert np.abs(np.roots(characteristic)).max() < 1.0
    omega = np.geomspace(1.0, math.pi / period * 0.999, 20000)
    z = np.exp(1j * omega * period)
    loop = np.polyval(loop_num, z) / np.polyval(loop_den, z)
    crossing = np.argmin(np.abs(np.abs(loop) - 1.0))
    phase_margin = 180.0 + math.degrees(np.angle(loop[crossing]))
    assert phase_margin >= 45.0 - 0.5
    assert phase_margin == pytest.approx(tuning.phase_margin_deg, abs=1.0)
    below = np.flatnonzero(np.diff(np.sign(np.imag(loop))) != 0)
    gains_at_180 = [abs(loop[k]) for k in below if np.real(loop[k]) < 0]
    assert -20 * math.log10(max(gains_at_180)) >= 6.0 - 0.1
    count = 2 * math.pi / 4096
    assert (gains.kp + gains.kd / (tf + period)) * count <= 0.1 * MOTOR.supply_voltage + 1e-9
    assert tuning.count_kick_v == pytest.approx((gains.kp + gamma) * count)
    assert 1.0 <= tuning.placed_bandwidth_hz <= 250.0


def test_a_slightly_unstable_or_marginal_loop_has_no_bandwidth():
    """Closed-loop poles at 0.25 +/- 0.19j (1/(s (s - 0.5)) under Kp 0.1) and at +/-j
    (1/s^2 under Kp 1): no bandwidth, NaN."""
    growing = ct.tf([1.0], [1.0, -0.5, 0.0])
    assert math.isnan(control.closed_loop_bandwidth_hz(growing, PidGains(0.1, 0.0, 0.0)))
    marginal = ct.tf([1.0], [1.0, 0.0, 0.0])
    assert math.isnan(control.closed_loop_bandwidth_hz(marginal, PidGains(1.0, 0.0, 0.0)))


def test_ziegler_nichols_on_a_slow_plant():
    """1 / (s (s + 1)) with a 3 s delay: the phase crosses -180 deg at 0.40 rad/s (below
    1 rad/s), the gain margin is 0.43; Tu = 2 pi / 0.3975 = 15.8 s."""
    slow = control.linearized_servo_plant(1.0, 1.0, 1.0, 3.0)
    margins = ct.stability_margins(slow)
    gain_margin, crossover = margins[0], margins[3]
    tuned = control.ziegler_nichols(slow)
    assert tuned.ultimate_period_s == pytest.approx(2 * math.pi / crossover, rel=1e-9)
    assert tuned.ultimate_gain == pytest.approx(gain_margin, rel=1e-9)
    assert crossover < 1.0
