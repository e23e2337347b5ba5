"""The gimbaled gyroscope against scipy: solve_ivp of its gimbal equation with the spin
axis turned by scipy's rotations (the plug-in's docstring states the model; this test
shares none of its code). The old check recomputed the plug-in's own torque formula."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.spatial.transform import Rotation

from rig.devices import ToolState
from rig.plugins import make_device, plugin_manager

SPIN_INERTIA = 3e-5  # the defaults, kg m^2 and rpm
MOMENTUM = SPIN_INERTIA * 20000.0 * 2 * math.pi / 60.0
STIFFNESS, DAMPING = 0.1, 0.04
TRANSVERSE = SPIN_INERTIA / 2.0  # a thin disc
RATE = np.array([0.0, 2.0, 0.0])  # the hand turns about EX/FL at 2 rad/s, tool at home
SPIN, GIMBAL = np.array([1.0, 0.0, 0.0]), np.array([0.0, 0.0, 1.0])


def _momentum(beta: float) -> np.ndarray:
    return MOMENTUM * Rotation.from_rotvec(beta * GIMBAL).apply(SPIN)


def _reference(duration: float):
    def rhs(_, y):
        beta, rate = y
        drive = -GIMBAL @ np.cross(RATE, _momentum(beta))
        return [rate, (drive - DAMPING * rate - STIFFNESS * beta) / TRANSVERSE]

    return solve_ivp(rhs, (0.0, duration), [0.0, 0.0], method="Radau", rtol=1e-10,
                     atol=1e-12, dense_output=True)


def test_the_gimbal_follows_its_equation_and_the_hand_feels_the_precessing_wheel():
    device = make_device(plugin_manager(), "gyroscope", {"gimbal": True}, "test")
    state = ToolState(twist=np.concatenate([np.zeros(3), RATE]))
    dt, steps = 1e-3, 400
    torques = np.array([device.wrench(state, dt)[3:] for _ in range(steps)])
    solution = _reference(steps * dt)
    beta, rate = solution.sol(steps * dt)
    # the gimbal swings a long way (the slow mode k/c = 2.5 1/s): tens of degrees
    assert math.degrees(beta) > 20.0
    assert device.gimbal_angle == pytest.approx(beta, rel=0.01)
    assert device.gimbal_rate == pytest.approx(rate, rel=0.02)
    # the torque on the hand: -(omega + beta' g) x H - J_t beta'' g, from the reference
    acceleration = solution.sol(steps * dt + 1e-6)[1] - solution.sol(steps * dt - 1e-6)[1]
    acceleration /= 2e-6
    expected = (-np.cross(RATE + rate * GIMBAL, _momentum(beta))
                - TRANSVERSE * acceleration * GIMBAL)
    np.testing.assert_allclose(torques[-1], expected, atol=0.01 * np.linalg.norm(expected))
    # what passes about the gimbal axis is only the spring and the damper, and it
    # opposes the EX/FL rate on the input axis g x s (it dissipates)
    assert torques[-1][2] == pytest.approx(STIFFNESS * beta + DAMPING * rate, rel=0.02)
    assert torques[-1] @ RATE < 0.0


def test_the_gimbal_spins_up_at_the_rate_a_thin_disc_allows():
    """The first half millisecond, in 10 us steps: the gimbal rate rises with the time
    constant J_t / c = 0.37 ms of a thin disc's transverse inertia (J / 2); with J it
    would reach 0.49 of its plateau instead of 0.74."""
    device = make_device(plugin_manager(), "gyroscope", {"gimbal": True}, "test")
    state = ToolState(twist=np.concatenate([np.zeros(3), RATE]))
    dt, steps = 1e-5, 50
    for _ in range(steps):
        device.wrench(state, dt)
    _, rate = _reference(steps * dt).sol(steps * dt)
    assert device.gimbal_rate == pytest.approx(rate, rel=0.03)
    plateau = 2.0 * MOMENTUM / DAMPING  # -g . (omega x H) / c at beta = 0
    assert 0.65 < rate / plateau < 0.8
