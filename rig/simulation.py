"""The servo loop: setpoints -> drives -> PyBullet world -> sensors, step by step.

Pure orchestration: the world (rig.physics) does the physics, the drive
(rig.actuators) the motors and control, and this module steps them together and keeps
what each step measured in preallocated arrays.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numba
import numpy as np

from rig import dynamics, kinematics
from rig.actuators import ServoDrive
from rig.geometry import PlatformGeometry
from rig.physics import RigState, RigWorld
from rig.replay import ServoTrajectory

__all__ = ["SimulationRecord", "simulate"]


@dataclass(frozen=True)
class SimulationRecord:
    """Everything measured, one row per physics step (SI units)."""

    t: np.ndarray
    setpoints: np.ndarray
    servo_angles: np.ndarray
    servo_rates: np.ndarray
    servo_torques: np.ndarray
    motor_voltages: np.ndarray
    motor_currents: np.ndarray
    motor_power: np.ndarray
    platform_poses: np.ndarray
    wrist_angles: np.ndarray
    loop_errors: np.ndarray
    tool_wrenches: np.ndarray


_RECORDED = dict(RigState.RECORDED)


@numba.njit(cache=True)
def _record(rows, k, state_row, telemetry_row) -> None:
    """rows[k] = [the state's recorded fields, the drive's voltage, current, power]."""
    row = rows[k]
    width = state_row.size
    for i in range(width):
        row[i] = state_row[i]
    for i in range(18):
        row[width + i] = telemetry_row[6 + i]


def _jacobian_inverse(geometry: PlatformGeometry, state: RigState) -> np.ndarray:
    """J^-1 (6, 6) at the measured configuration: the platform twist per servo rate."""
    return kinematics.jacobian_inverse(geometry, state.platform_pose[None],
                                       state.servo_angles[None])[0]


StepObserver = Callable[[int, RigState], None]
SetpointSource = Callable[[int, RigState], tuple[np.ndarray, np.ndarray, np.ndarray]]


def simulate(
    world: RigWorld,
    drive: ServoDrive,
    trajectory: ServoTrajectory,
    *,
    inertia_refresh_s: float = 0.05,
    on_step: StepObserver | None = None,
    before_step: StepObserver | None = None,
    setpoint_source: SetpointSource | None = None,
    loaded: bool = False,
) -> SimulationRecord:
    """Drive the world along the servo trajectory, one physics step per sample.

    The trajectory must be sampled at the world's physics rate, starting where the rig
    is. Every ``inertia_refresh_s`` the servo-space inertia is recomputed at the measured
    configuration and handed to the drive; a drive that asks for it (the ideal motor) also
    gets the static gravity torque there and the trajectory's inertial torque M s'' as
    feed-forward.

    ``before_step(k, state)`` runs before each step (devices push their loads then);
    ``setpoint_source(k, state)`` returns the step's (angles, rates, accelerations)
    when the setpoints are made online (emulate mode), instead of the trajectory's.
    ``loaded``: the drive already carries the tool's load (a later segment of a run
    whose devices pushed a load before, rig.emulate.DeviceRun).
    """
    steps = trajectory.t.size
    dt = world.dt
    if steps > 1 and not np.allclose(np.diff(trajectory.t), dt, rtol=1e-6, atol=1e-12):
        raise ValueError(f"trajectory must be sampled at the physics step {dt:g} s")
    refresh_every = max(1, round(inertia_refresh_s / dt))
    wants_feedforward = drive.wants_feedforward
    geometry, gravity = world.geometry, world.gravity
    rotor = world.settings.reflected_rotor_inertia

    # one row per step: the state's recorded fields, then the drive's voltage, current
    # and power (its telemetry row less the torque); split into fields after the loop
    state_width = world.state.row.size
    voltage_at, current_at, power_at = (
        slice(state_width + 6 * i, state_width + 6 * i + 6) for i in range(3)
    )
    rows = np.empty((steps, state_width + 18))
    setpoints, setpoint_rates = trajectory.angles, trajectory.rates
    accelerations = trajectory.accelerations
    made = None
    if setpoint_source is not None:  # rows [angles, rates, accelerations] per step
        made = np.empty((steps, 3, 6))
        setpoints, setpoint_rates, accelerations = made[:, 0], made[:, 1], made[:, 2]
    static = np.zeros(6)
    mass = np.eye(6)
    state = world.state
    j_inverse = None  # J^-1 at the last refresh, once a load is pushed on the tool
    step, drive_torques = world.step, drive.torques  # (this loop runs every physics step)
    angles_at, rates_at = _RECORDED["servo_angles"], _RECORDED["servo_rates"]
    if loaded:
        j_inverse = _jacobian_inverse(geometry, state)
    for k in range(steps):
        if before_step is not None:
            before_step(k, state)
        if made is not None:
            made[k] = setpoint_source(k, state)
        if k % refresh_every == 0:
            mass = dynamics.servo_mass_matrix(
                geometry, state.platform_pose, state.servo_angles, rotor, world.payload
            )
            drive.set_mass_matrix(mass)
            if wants_feedforward:  # gravity's share, refreshed with the inertia
                static = dynamics.static_servo_torques(
                    geometry, state.platform_pose, gravity, state.servo_angles, world.payload
                )
            if j_inverse is not None:
                j_inverse = _jacobian_inverse(geometry, state)
        if j_inverse is not None or world.tool_loaded:
            # what is pushed on the tool this step enters the drive's implicit step as a
            # load on the horns, J^-T [F; M] (the virtual work of the wrench)
            if j_inverse is None:
                drive.carry_load()
                j_inverse = _jacobian_inverse(geometry, state)
            drive.horn_load = j_inverse.T @ world.tool_load
        feedforward = static + mass @ accelerations[k] if wants_feedforward else None
        sensed = state.row
        torques = drive_torques(
            sensed[angles_at], sensed[rates_at], setpoints[k], setpoint_rates[k], feedforward
        )
        state = step(torques)
        _record(rows, k, state.row, drive.telemetry.row)
        if on_step is not None:
            on_step(k, state)
    if j_inverse is not None:
        drive.horn_load = None
    fields = {name: rows[:, where].copy() for name, where in RigState.RECORDED}
    return SimulationRecord(
        t=trajectory.t + dt,
        setpoints=np.array(setpoints, dtype=float),
        servo_angles=fields["servo_angles"],
        servo_rates=fields["servo_rates"],
        servo_torques=fields["servo_torques"],
        motor_voltages=rows[:, voltage_at].copy(),
        motor_currents=rows[:, current_at].copy(),
        motor_power=rows[:, power_at].copy(),
        platform_poses=fields["platform_pose"],
        wrist_angles=fields["wrist_angles"],
        loop_errors=fields["loop_error"],
        tool_wrenches=fields["tool_wrench"],
    )
