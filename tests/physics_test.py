"""The rig in PyBullet: statics, free fall, holding, tremor, loop closure, the guard."""

from __future__ import annotations

import math

import numpy as np
import pybullet
import pytest

from rig import dynamics, kinematics, physics
from rig.actuators import DCMotorDrive, IdealDrive
from rig.errors import PhysicsError
from rig.geometry import PlatformGeometry
from rig.inertia import horn_inertia, platform_inertia, tool_inertia
from rig.physics import GRAVITY_PRESETS, RigWorld, WorldSettings
from rig.replay import ServoTrajectory
from rig.simulation import simulate

GEOMETRY = PlatformGeometry()


def _hold_trajectory(world: RigWorld, duration_s: float) -> ServoTrajectory:
    t = np.arange(round(duration_s / world.dt)) * world.dt
    zeros = np.zeros((t.size, 6))
    return ServoTrajectory(t, zeros, zeros, zeros)


def _tremor_trajectory(world: RigWorld, duration_s: float, frequency_hz: float = 5.0,
                       amplitude_deg: float = 5.0) -> tuple[ServoTrajectory, np.ndarray]:
    t = np.arange(round(duration_s / world.dt)) * world.dt
    ramp = np.clip(t / 0.5, 0.0, 1.0)
    poses = np.zeros((t.size, 6))
    for axis, phase in zip((3, 4, 5), (0.0, 1.0, 2.0), strict=True):
        poses[:, axis] = ramp * math.radians(amplitude_deg) * np.sin(
            2 * np.pi * frequency_hz * t + phase
        )
    return ServoTrajectory.from_poses(world.geometry, t, poses), poses


@pytest.mark.parametrize("gravity", ["flexion", "down", (3.0, -4.0, -8.0)])
def test_holding_torques_equal_the_static_torques(gravity) -> None:
    """Servo torques at rest = J^-T (platform + tool weight) + horn and rod weights."""
    with RigWorld(GEOMETRY, WorldSettings(gravity=gravity)) as world:
        record = simulate(world, IdealDrive(world.dt, feedforward=False),
                          _hold_trajectory(world, 0.6))
        assert np.abs(record.servo_rates[-1]).max() < 1e-4
        expected = dynamics.static_servo_torques(
            GEOMETRY, record.platform_poses[-1], world.gravity, record.servo_angles[-1]
        )
        measured = record.servo_torques[-1]
        assert np.abs(measured - expected).max() <= 0.05 * np.abs(expected).max()


def _held(drive_of, loaded: bool = False) -> np.ndarray:
    """Servo angles less their setpoints (rad) of a 0.6 s hold at home under gravity
    ``flexion``."""
    with RigWorld(GEOMETRY, WorldSettings(gravity="flexion")) as world:
        record = simulate(world, drive_of(world.dt), _hold_trajectory(world, 0.6),
                          loaded=loaded)
    return record.servo_angles - record.setpoints


def test_gravity_feed_forward_holds_home_without_the_sag_of_the_bare_loop() -> None:
    """A drive that asks for feed-forward gets gravity's static torque: under the paper's
    PID (Table 2) PyBullet's rig then holds home with a small fraction of the sag the
    same loop shows carrying gravity by its error and integral alone after 0.6 s (a
    regression once dropped gravity's share unless a device pushed on the tool)."""
    bare = np.abs(_held(lambda dt: DCMotorDrive(dt, feedforward=False))[-1]).max()
    fed = np.abs(_held(lambda dt: DCMotorDrive(dt, feedforward=True))[-1]).max()
    assert bare > 0.01  # 0.038 rad, measured
    assert fed < 0.1 * bare  # 0.0018 rad, measured


def test_a_drive_carrying_no_load_follows_as_without_one() -> None:
    """The servo loop's loaded path with a zero load on the tool gives the same motion
    as the unloaded path, feed-forward included."""
    for drive_of in (IdealDrive, lambda dt: DCMotorDrive(dt, feedforward=True)):
        np.testing.assert_allclose(_held(drive_of, loaded=True), _held(drive_of),
                                   rtol=0, atol=1e-12)


def _potential_energy(pose: np.ndarray, angles: np.ndarray, gravity: np.ndarray) -> float:
    tips = kinematics.horn_tips(GEOMETRY, angles[None])[0]
    points = kinematics.platform_points(GEOMETRY, pose[None])[0]
    energy = 0.0
    for i in range(6):
        horn = horn_inertia(GEOMETRY, i)
        horn_centre = GEOMETRY.base_anchors[i] + 0.5 * (tips[i] - GEOMETRY.base_anchors[i])
        energy -= horn.mass * gravity @ horn_centre
        energy -= GEOMETRY.rod_mass * gravity @ (0.5 * (tips[i] + points[i]))
    rotation = kinematics.rotation_matrices(pose[3], pose[4], pose[5])
    origin = pose[:3] + np.array([0.0, 0.0, GEOMETRY.home_height])
    for body in (platform_inertia(GEOMETRY), tool_inertia(GEOMETRY)):
        energy -= body.mass * gravity @ (origin + rotation @ body.centre)
    return energy


# The servo-space inertia and the static torques are checked against an independent
# reference (finite-difference kinetic and potential energies, textbook inertias) in
# tests/dynamics_test.py; PyBullet's own masses and inertias in tests/inertia_test.py.


def test_unpowered_platform_falls_as_physics_says() -> None:
    with RigWorld(GEOMETRY, WorldSettings(gravity="flexion")) as world:
        gravity = world.gravity
        rotor = world.settings.reflected_rotor_inertia
        mass = dynamics.servo_mass_matrix(GEOMETRY, np.zeros(6), np.zeros(6), rotor)
        # generalized gravity force = minus the holding torque
        expected_acceleration = np.linalg.solve(
            mass, -dynamics.static_servo_torques(GEOMETRY, np.zeros(6), gravity)
        )
        start_energy = _potential_energy(np.zeros(6), np.zeros(6), gravity)
        state = world.step(np.zeros(6))
        acceleration = state.servo_rates / world.dt
        scale = np.abs(expected_acceleration).max()
        assert np.abs(acceleration - expected_acceleration).max() < 0.05 * scale
        for _ in range(39):
            state = world.step(np.zeros(6))
        # energy: what gravity gave equals the kinetic energy, joints are frictionless
        mass = dynamics.servo_mass_matrix(GEOMETRY, state.platform_pose, state.servo_angles,
                                          rotor)
        kinetic = 0.5 * state.servo_rates @ mass @ state.servo_rates
        released = start_energy - _potential_energy(state.platform_pose, state.servo_angles,
                                                    gravity)
        assert released > 1e-4  # it really fell
        assert kinetic == pytest.approx(released, rel=0.03)


def test_papers_pid_holds_the_platform_at_home() -> None:
    with RigWorld(GEOMETRY, WorldSettings(gravity="flexion")) as world:
        record = simulate(world, DCMotorDrive(world.dt), _hold_trajectory(world, 2.0))
    assert np.degrees(np.abs(record.wrist_angles[-1])).max() < 0.5
    assert np.abs(record.platform_poses[-1, :3]).max() < 5e-3
    assert np.abs(record.servo_rates[-1]).max() < 0.02
    assert record.loop_errors.max() < 5e-5


def test_tremor_keeps_the_loops_closed_and_the_platform_follows() -> None:
    """5 Hz, 5 deg on all three axes at 1 kHz with the paper's DC motors and PID."""
    with RigWorld(GEOMETRY, WorldSettings(physics_hz=1000.0)) as world:
        trajectory, poses = _tremor_trajectory(world, 1.5)
        record = simulate(world, DCMotorDrive(world.dt), trajectory)
    assert record.loop_errors.max() < 0.05e-3
    settled = trajectory.t > 0.7
    for axis in range(3):
        commanded, measured = poses[settled, 3 + axis], record.wrist_angles[settled, axis]
        assert np.corrcoef(commanded, measured)[0, 1] > 0.99
        assert np.sqrt(np.mean((commanded - measured) ** 2)) < math.radians(0.5)
    # the measured angles come from the platform pose, not from the command
    assert not np.allclose(record.wrist_angles[settled], poses[settled, 3:], atol=1e-6)


def test_ideal_motor_follows_and_reports_its_needs() -> None:
    with RigWorld(GEOMETRY) as world:
        trajectory, poses = _tremor_trajectory(world, 1.0)
        record = simulate(world, IdealDrive(world.dt), trajectory)
    settled = trajectory.t[:-1] > 0.6
    # the state after step k is measured at t[k] + dt, where the command is poses[k + 1]
    error = np.abs(record.wrist_angles[:-1][settled] - poses[1:, 3:][settled])
    assert np.degrees(error).max() < 0.05
    assert np.all(np.isfinite(record.motor_power))
    assert record.motor_power == pytest.approx(record.servo_torques * record.servo_rates,
                                               abs=0.05 * np.abs(record.motor_power).max())


def test_same_run_twice_gives_identical_numbers() -> None:
    results = []
    for _ in range(2):
        with RigWorld(GEOMETRY) as world:
            trajectory, _ = _tremor_trajectory(world, 0.3)
            results.append(simulate(world, DCMotorDrive(world.dt), trajectory))
    np.testing.assert_array_equal(results[0].wrist_angles, results[1].wrist_angles)
    np.testing.assert_array_equal(results[0].servo_torques, results[1].servo_torques)


def test_reset_returns_to_home_with_every_loop_closed() -> None:
    with RigWorld(GEOMETRY) as world:
        assert world.state.loop_error < 1e-11  # URDF numbers carry 12 digits
        trajectory, _ = _tremor_trajectory(world, 0.3)
        simulate(world, DCMotorDrive(world.dt), trajectory)
        assert np.abs(world.state.platform_pose).max() > 1e-4
        world.reset()
        assert world.state.loop_error < 1e-11  # URDF numbers carry 12 digits
        assert world.time == 0.0
        np.testing.assert_allclose(world.state.platform_pose, np.zeros(6), atol=1e-12)


def test_sensors_read_what_pybullet_reports() -> None:
    """Pose, wrist angles and loop-closure gap (filled in by a compiled kernel) against
    PyBullet's own base state and the links' centres of mass, during a tremor."""
    checked = []

    def compare(k: int, state) -> None:
        if k % 97:
            return
        client = world.client
        position, orientation = pybullet.getBasePositionAndOrientation(world.platform, client)
        rotation = np.array(pybullet.getMatrixFromQuaternion(orientation)).reshape(3, 3)
        pose = state.platform_pose
        np.testing.assert_allclose(pose[:3] + np.array([0.0, 0.0, GEOMETRY.home_height]), position,
                                   rtol=0, atol=1e-15)
        np.testing.assert_allclose(kinematics.rotation_matrices(*pose[3:]), rotation,
                                   rtol=0, atol=1e-14)
        np.testing.assert_array_equal(state.wrist_angles, pose[3:])
        # the constraints pin the two links' centres of mass (index 0 of a link state)
        gaps = [np.linalg.norm(np.subtract(
            pybullet.getLinkState(world.legs, end, 0, 1, client)[0],
            pybullet.getLinkState(world.platform, anchor, 0, 1, client)[0]))
            for end, anchor in zip(world.rod_ends, world.platform_anchors, strict=True)]
        assert state.loop_error == pytest.approx(max(gaps), rel=1e-6, abs=1e-13)
        assert gaps[state.worst_leg] >= max(gaps) - 1e-13
        checked.append(max(gaps))

    with RigWorld(GEOMETRY) as world:
        trajectory, _ = _tremor_trajectory(world, 0.6)
        simulate(world, DCMotorDrive(world.dt), trajectory, on_step=compare)
    assert len(checked) == 7 and max(checked) > 2e-8  # real, non-zero gaps were compared


def test_a_non_finite_reading_stops_the_run() -> None:
    with RigWorld(GEOMETRY) as world:
        row = world.state._row.copy()
        row[physics._POSE.start + 2] += GEOMETRY.home_height  # back to the raw reading
        args = (world._anchors, GEOMETRY.home_height, *world._limits)
        assert physics._complete_and_check(row.copy(), *args)[2]
        row[physics._WRENCH.start] = math.nan  # the tool wrench too, not only the motion
        assert not physics._complete_and_check(row, *args)[2]


def test_guard_stops_an_unstable_run_with_time_and_place() -> None:
    with RigWorld(GEOMETRY) as world, pytest.raises(PhysicsError, match=r"^t = 0\.\d+ s: "):
        for _ in range(2000):
            world.step(np.full(6, 50.0))


def test_gravity_presets_and_bad_settings() -> None:
    assert np.linalg.norm(GRAVITY_PRESETS["flexion"]) == pytest.approx(9.80665)
    with pytest.raises(ValueError, match="gravity must be one of"):
        WorldSettings(gravity="sideways")
    with pytest.raises(ValueError, match="physics_hz must be >= 100"):
        WorldSettings(physics_hz=50.0)
