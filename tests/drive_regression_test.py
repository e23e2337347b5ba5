"""The exact step's numbers, stored before its maps were made cheaper (a 12x12 matrix
exponential and two solves instead of Van Loan's 36x36 block): the same drives on the
same linear servo dynamics must give the same angles and telemetry to 1e-9."""

from __future__ import annotations

import numpy as np
import pytest

from rig import dynamics
from rig.actuators import DCMotor, DCMotorDrive, DigitalDCMotorDrive
from rig.control import PidGains
from rig.geometry import PlatformGeometry

DT = 1e-3
GAINS = PidGains(2.0, 1.0, 0.05, 0.002)

STORED = {
    "digital": [
        0.1284754354171438, 0.13227634130781937, 0.11377729108740588,
        0.10756241047948312, 0.12947945228081828, 0.13152801405034967,
        14.688122684670658, 15.597917241877155, 15.20911452386813,
        61.12925033176195, 70.87378399964301, 63.39739980427781,
    ],
    "continuous": [
        0.017015674134397973, -0.02569588225783696, -0.029483541525789574,
        0.003059948192518392, 0.04326034412489184, 0.05935586048141437,
        45.12900898784225, 38.06381256210408, 24.64290202337662,
        255.18457145485974, 231.17964473250555, 157.60397187445008,
    ],
    "friction": [
        0.004905936091436404, 0.005264745773292143, -0.00497076957939765,
        -0.010276516154600023, -1.5808908846463496e-05, 0.004496971059936835,
        1.8991832771315913, 1.9561323491941631, 1.8679486040510551,
        22.273329757539766, 25.5555331198039, 24.807680153487354,
    ],
    "inductive": [
        0.12674482701945763, 0.1320319065678624, 0.1126174670527779,
        0.10604270313034059, 0.12922851893992646, 0.12999093152573313,
        14.677174699091742, 15.281570278622185, 15.294480794233182,
        61.409221180589626, 70.97316856127695, 63.63729843898075,
    ],
}


def _trace(kind: str) -> np.ndarray:
    """Final angles (6) and the sums of |torque| and |voltage| on servos 1, 3, 5 of a
    300-step run: a sine setpoint, a constant load, the inertia refreshed every 50 ms."""
    motor = {"digital": DCMotor(), "continuous": DCMotor(),
             "friction": DCMotor(coulomb_friction=0.005, viscous_friction=0.01,
                                 gear_efficiency=0.8),
             "inductive": DCMotor(inductance=5e-3)}[kind]
    drive = DCMotorDrive(DT, motor) if kind == "continuous" else DigitalDCMotorDrive(
        DT, motor, GAINS)
    angles, rates = np.zeros(6), np.zeros(6)
    sums = np.zeros(24)
    for k in range(300):
        if k % 50 == 0:
            mass = dynamics.servo_mass_matrix(PlatformGeometry(tool_mass=0.45 + 0.1 * k / 50),
                                              np.zeros(6), angles, motor.reflected_inertia)
            drive.set_mass_matrix(mass)
        setpoint = 0.05 * np.sin(2 * np.pi * 5 * k * DT + np.arange(6))
        torque = drive.torques(angles, rates, setpoint, np.zeros(6))
        sums += np.abs(drive.telemetry.row)
        rates = rates + DT * np.linalg.solve(mass, torque + (0.0 if kind == "friction" else 0.05))
        angles = angles + DT * rates
    return np.concatenate((angles, sums[:12:2]))


@pytest.mark.parametrize("kind", list(STORED))
def test_drive_reproduces_its_stored_numbers(kind: str) -> None:
    assert _trace(kind) == pytest.approx(np.array(STORED[kind]), rel=1e-9, abs=1e-12)
