"""The replay servo loop's results equal the values stored before its per-step work was
made cheaper (issue 17: fewer PyBullet queries, no per-step bookkeeping arrays).

``tests/data/replay_loop_reference.npz`` holds 0.8 s (every eighth step) of a 5 Hz, 5 deg
three-axis tremor replayed by ``rig.simulation.simulate`` with the paper's continuous DC
drive, the digital DC drive (tuned gains, one sample of delay), the ideal drive (with its
gravity and inertia feed-forward), and the continuous drive carrying a load pushed on the
tool every step (the drives' horn-load path), first simulated by main at e8a32cf. The ideal
case was simulated again once gravity's static torque reached the feed-forward of a drive
carrying no load (it had been left out since d434282); the other three cases kept their
values bit for bit. The loop must give the same numbers to 1e-9. Regenerate (only after a
deliberate change of the physics) by running ``PYTHONPATH=. python
tests/replay_loop_reference_test.py`` against the code whose results are the reference.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from rig import dynamics
from rig.actuators import DCMotor, DCMotorDrive, DigitalDCMotorDrive, IdealDrive
from rig.control import digital_pid
from rig.geometry import PlatformGeometry
from rig.physics import RigWorld, WorldSettings
from rig.replay import ServoTrajectory
from rig.simulation import SimulationRecord, simulate

REFERENCE = Path(__file__).parent / "data" / "replay_loop_reference.npz"
DURATION_S = 0.8
STRIDE = 8  # every eighth physics step is stored (the file stays small)
CASES = ("continuous", "digital", "ideal", "continuous_tool_load")
FIELDS = ("t", "setpoints", "servo_angles", "servo_rates", "servo_torques", "motor_voltages",
          "motor_currents", "motor_power", "platform_poses", "wrist_angles", "loop_errors",
          "tool_wrenches")


def _tremor(world: RigWorld) -> ServoTrajectory:
    t = np.arange(round(DURATION_S * world.physics_hz)) * world.dt
    ramp = np.clip(t / 0.3, 0.0, 1.0)
    poses = np.zeros((t.size, 6))
    for axis, phase in zip((3, 4, 5), (0.0, 1.0, 2.0), strict=True):
        poses[:, axis] = ramp * math.radians(5.0) * np.sin(2 * np.pi * 5.0 * t + phase)
    return ServoTrajectory.from_poses(world.geometry, t, poses)


def replay(case: str) -> dict[str, np.ndarray]:
    """The case's record fields, every STRIDE-th step, and the world's final state row."""
    geometry = PlatformGeometry()
    with RigWorld(geometry, WorldSettings(physics_hz=1000.0)) as world:
        trajectory = _tremor(world)
        before_step = None
        if case == "digital":
            motor = DCMotor()
            modes = tuple(float(m) for m in np.linalg.eigvalsh(dynamics.servo_mass_matrix(
                geometry, np.zeros(6), np.zeros(6), motor.reflected_inertia)))
            drive = DigitalDCMotorDrive(world.dt, motor,
                                        digital_pid(motor.armature, modes, 1000.0, 1).gains)
        elif case == "ideal":
            drive = IdealDrive(world.dt)
        else:
            drive = DCMotorDrive(world.dt)
        if case == "continuous_tool_load":
            def before_step(k: int, state) -> None:  # a 2 N, 0.05 N m load, turning
                phase = 2 * np.pi * 3.0 * k * world.dt
                point = state.platform_pose[:3] + np.array([0.0, 0.0, geometry.home_height
                                                            + 0.05])
                world.push_tool(np.array([2.0 * math.cos(phase), 2.0 * math.sin(phase), 0.5]),
                                np.array([0.0, 0.05 * math.sin(phase), 0.0]), point)
        record: SimulationRecord = simulate(world, drive, trajectory, before_step=before_step)
        values = {field: getattr(record, field)[::STRIDE] for field in FIELDS}
        values["final_row"] = world.state._row.copy()
        values["final_acceleration"] = world.state.platform_acceleration.copy()
    return values


@pytest.fixture(scope="module")
def reference() -> dict[str, np.ndarray]:
    with np.load(REFERENCE) as stored:
        return dict(stored)


@pytest.mark.parametrize("case", CASES)
def test_replay_loop_equals_the_stored_values(case: str, reference) -> None:
    values = replay(case)
    for field, value in values.items():
        np.testing.assert_allclose(value, reference[f"{case}/{field}"], rtol=0, atol=1e-9,
                                   err_msg=f"{case}: {field}")


if __name__ == "__main__":
    stored = {f"{case}/{field}": value for case in CASES
              for field, value in replay(case).items()}
    np.savez_compressed(REFERENCE, **stored)
    print(f"wrote {REFERENCE} ({REFERENCE.stat().st_size} bytes)")
