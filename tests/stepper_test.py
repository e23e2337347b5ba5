"""Stepper servos: holding a load as the analytic 1-DOF equilibrium says, losing steps
past the pull-out torque (reported with time and servo), and replaying in the rig."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from rig import dynamics
from rig.actuator_catalogue import catalogue_stepper, stepper_models
from rig.geometry import PlatformGeometry
from rig.run import run_scenario
from rig.scenario import parse_scenario
from rig.stepper import StepperDrive

DT = 1e-3


def _hold(load_share: float, steps: int = 800) -> tuple[StepperDrive, np.ndarray, float]:
    """Servo 3 of the rig's linear servo dynamics (PyBullet's symplectic Euler) under a
    load ramped in over 0.4 s (so the lightly damped rotor does not ring), its setpoint
    held at 0; detent torque off for the analytic check."""
    motor = dataclasses.replace(catalogue_stepper("AS1010-0000")[0], detent_torque=0.0)
    mass = dynamics.servo_mass_matrix(PlatformGeometry(), np.zeros(6), np.zeros(6),
                                      motor.reflected_inertia)
    drive = StepperDrive(DT, motor, "AS1010-0000")
    drive.set_mass_matrix(mass)
    load = np.zeros(6)
    load[2] = load_share * motor.holding_torque
    angles, rates = np.zeros(6), np.zeros(6)
    history = []
    for k in range(steps):
        torque = drive.torques(angles, rates, np.zeros(6), np.zeros(6))
        rates = rates + DT * np.linalg.solve(mass, torque + min(1.0, k / 400) * load)
        angles = angles + DT * rates
        history.append(angles[2])
    return drive, np.array(history), motor.rotor_teeth


def test_a_load_below_the_holding_torque_deflects_the_rotor_as_the_equilibrium_says() -> None:
    """T_h sin(N_r theta) = load: theta = asin(0.7) / N_r, with no step lost."""
    drive, history, teeth = _hold(0.7)
    assert np.mean(history[-100:]) == pytest.approx(math.asin(0.7) / teeth, rel=0.01)
    assert drive.lost_steps == [] and not drive.lost_full_steps.any()


def test_a_load_past_the_pull_out_torque_loses_steps_and_reports_them() -> None:
    drive, history, teeth = _hold(1.3, steps=500)
    assert abs(history[-1]) > 2 * math.pi / teeth  # slipped by more than a rotor tooth
    events = [event for event in drive.lost_steps if event.servo == 2]
    assert events and all(abs(event.full_steps) % 4 == 0 for event in events)
    assert 0.3 < events[0].time < 0.5  # once the ramped load passes T_h
    record = drive.describe()
    assert record["lost_full_steps"][2] == sum(event.full_steps for event in events)
    assert record["lost_steps"][0]["servo"] >= 1 and record["lost_steps"][0]["time_s"] > 0.0


def test_pull_out_torque_falls_above_the_corner_speed() -> None:
    motor = catalogue_stepper("AS1010-0000")[0]
    speeds = np.array([0.0, 0.5 * motor.corner_speed, motor.corner_speed, motor.no_load_speed])
    assert motor.pull_out_torque(speeds) == pytest.approx(
        [motor.holding_torque, motor.holding_torque, motor.holding_torque, 0.0], abs=1e-12)


def test_a_stepper_replays_a_tremor_in_the_rig(tmp_path) -> None:
    assert "AS1050-0xxx" in stepper_models()
    scenario = parse_scenario({
        "name": "as1050", "duration_s": 2.5,
        "rig": {"actuator": {"kind": "stepper", "model": "AS1050-0xxx"}},
        "input": {"synthetic": {"frequency_hz": 5, "amplitude_deg": [3, 3, 3],
                                "duration_s": 2.5, "rate_hz": 200}},
        "outputs": {"figures": False, "rerun": "off"},
    })
    run = run_scenario(scenario, tmp_path, tmp_path / "out")["runs"]["unsuppressed"]
    assert (run["drive"]["kind"], run["drive"]["controller"]) == ("stepper", "open_loop")
    assert run["drive"]["lost_steps"] == []
    assert min(axis["pearson_r"] for axis in run["axes"].values() if axis) > 0.99
