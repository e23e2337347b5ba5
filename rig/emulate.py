"""Devices on the rig, and emulate mode: the rig behaves like a wrist.

Why emulate mode: a stiff position servo rejects whatever a suppression device does, so
replay alone cannot show suppression. In emulate mode each wrist axis is a virtual wrist

    I q'' + B q' + K q = tau_tremor + tau_device,

the way haptic and hardware-in-the-loop rigs emulate a limb. tau_tremor is the inverse
dynamics of the input motion, I q_ref'' + B q_ref' + K q_ref, so that with no device the
rig reproduces the input. tau_device is the device's load on the tool (the wrench it
returns, which is also pushed onto the simulated tool, and the spring and damper forces
of bodies it adds), as generalized wrist torques about the pivot. The virtual wrist's
motion q drives the platform through IK and the servos, every physics step.

Gravity: the wrist also carries weight, tau_gravity(q), the hand's (``emulate.hand_*``)
and the devices' rigid bodies' under the world's gravity; tau_tremor includes the hand's
own along the input, so only a device's weight makes the wrist sag.

Coupling (``emulate.coupling``). ``sensor`` (the default): the devices act only on the
simulated bodies; tau_device is what an admittance controller makes of the simulated
force/torque sensor at the tool mount, sampled with noise, bias and latency, less the
modelled inertia and weight of the tool and the devices' rigid bodies (rig.force_sensor).
``ideal``: tau_device is the devices' own wrench, fed straight in (a labelled reference).
What the explicit loop cannot hold is refused before the first step (rig.emulate_limits).

Added mass. The load enters the virtual wrist one step late (an explicit coupling),
which goes unstable as a device's inertia approaches the hand's. The inertia a device
carries rigidly (its mass and inertia about the pivot) is therefore moved into the
left-hand side, I = I_hand + I_device, and only the device's active and spring loads stay
on the right: a heavy glove then simply slows the wrist down, as it would a real one.

Default wrist: inertia, damping and stiffness of the order measured for wrist
flexion-extension, radial-ulnar deviation and forearm pronation-supination by Charles &
Hogan (J. Neurophysiol. 2011) and Peaden & Charles (J. Biomech. 2014): I about 2.5e-3,
2.5e-3, 1.5e-3 kg m^2; B 0.03 N m s/rad; K 1.5, 1.0, 1.0 N m/rad (abad, exfl, supr).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numba
import numpy as np

from rig import device_imu, force_sensor, kinematics
from rig.actuators import ServoDrive
from rig.device_imu import DeviceImu, ImuSettings
from rig.devices import (
    WEARABLE_MAX_FORCE_N,
    WEARABLE_MAX_TORQUE_NM,
    Device,
    ToolState,
    check_wrench,
)
from rig.emulate_limits import check_rate_coupling, check_weight_holds
from rig.errors import KinematicsError, PluginError
from rig.force_sensor import ForceSensor, ForceSensorSettings
from rig.inertia import BodyInertia, tool_inertia
from rig.kinematics import poses_about_pivot
from rig.payload import combine_bodies, device_body
from rig.physics import RigState, RigWorld
from rig.plugins import DEFAULT_STEP_TIMEOUT_S, guarded_call, step_call, step_watchdog
from rig.postural_control import WearerHold, hold_from_spec
from rig.replay import ReplayCommand
from rig.signals import AXES
from rig.simulation import SimulationRecord, StepObserver, simulate
from rig.virtual_wrist import VirtualWrist, wrist_from_spec
from rig.wrist_gravity import wrist_gravity_torques

__all__ = ["simulate_with_devices"]


def _rigid_axis_inertia(devices: Sequence[Device], pivot: np.ndarray) -> np.ndarray:
    """Inertia the devices add about each wrist axis at home (parallel-axis), kg m^2."""
    total = np.zeros(3)
    for device in devices:
        body = device_body(device)
        arm = body.centre - pivot
        tensor = body.tensor + body.mass * ((arm @ arm) * np.eye(3) - np.outer(arm, arm))
        total += np.diag(tensor)
    return total


# The tool's readings of a step, one flat array (ToolState's fields are views of it):
_ANGLES, _RATES, _ACCELERATIONS, _POSITION = slice(0, 3), slice(3, 6), slice(6, 9), slice(9, 12)
_ROTATION, _TWIST, _IMU_RATE, _RATE_MAP = slice(12, 21), slice(21, 27), slice(27, 30), \
    slice(30, 39)
_DEVICES_AT = 39  # then per device: its arm R m (3,) and its IMU's specific force (3,)


@numba.njit(cache=True, error_model="numpy")
def _tool_readings(pose, twist, acceleration, last_rates, physics_hz, home_height, mounts,
                   gravity, row):
    """Fill a step's tool row from the sensed platform state; compiled (every step).

    Wrist angles and rates (omega = E q', E the Euler-rate map), the rates' backward
    difference, the platform origin and rotation (paper eq. 1), the twist, and what an
    IMU reads: the angular rate and, at each device's mount m, the specific force
    R^T (a + alpha x r + omega x (omega x r) - g) with r = R m.
    """
    theta, psi = pose[4], pose[5]
    ct, st, cp, sp = math.cos(theta), math.sin(theta), math.cos(psi), math.sin(psi)
    rate_map = row[_RATE_MAP].reshape((3, 3))
    rate_map[0, 0], rate_map[0, 1], rate_map[0, 2] = cp * ct, -sp, 0.0
    rate_map[1, 0], rate_map[1, 1], rate_map[1, 2] = sp * ct, cp, 0.0
    rate_map[2, 0], rate_map[2, 1], rate_map[2, 2] = -st, 0.0, 1.0
    wx, wy, wz = twist[3], twist[4], twist[5]
    phi_rate = (cp * wx + sp * wy) / ct
    row[3], row[4], row[5] = phi_rate, cp * wy - sp * wx, wz + st * phi_rate
    for a in range(3):
        row[a] = pose[3 + a]
        row[6 + a] = (row[3 + a] - last_rates[a]) * physics_hz
        last_rates[a] = row[3 + a]
        row[9 + a] = pose[a]
    row[11] += home_height
    rotation = row[_ROTATION].reshape((3, 3))
    kinematics.rotation_matrix(pose[3], pose[4], pose[5], rotation)
    row[_TWIST] = twist
    omega, alpha = twist[3:], acceleration[3:]
    for a in range(3):
        row[27 + a] = rotation[0, a] * wx + rotation[1, a] * wy + rotation[2, a] * wz
    for d in range(mounts.shape[0]):
        at = _DEVICES_AT + 6 * d
        arm = row[at:at + 3]
        for a in range(3):
            arm[a] = (rotation[a, 0] * mounts[d, 0] + rotation[a, 1] * mounts[d, 1]
                      + rotation[a, 2] * mounts[d, 2])
        spin = _cross(omega, arm)
        point = acceleration[:3] + _cross(alpha, arm) + _cross(omega, spin) - gravity
        for a in range(3):
            row[at + 3 + a] = (rotation[0, a] * point[0] + rotation[1, a] * point[1]
                               + rotation[2, a] * point[2])


@numba.njit(cache=True, error_model="numpy", inline="always")
def _cross(u, v):
    return np.array([u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2],
                     u[0] * v[1] - u[1] * v[0]])


@numba.njit(cache=True, error_model="numpy")
def _add_device_load(wrench, row, device, pivot, generalized, total, point):
    """One device's wrench [F; T] at its mount: the point it acts at (into ``point``), and
    its moment about the wrist pivot added to the step's generalized wrist torques
    (E^T moment) and to ``total`` [F; moment]. Returns False, adding nothing, for a
    wrench that rig.devices.check_wrench refuses (malformed, non-finite, or beyond a
    wearable's force or torque). Compiled."""
    if wrench.shape[0] != 6 or not np.all(np.isfinite(wrench)):
        return False
    fx, fy, fz, tx, ty, tz = wrench[0], wrench[1], wrench[2], wrench[3], wrench[4], wrench[5]
    if (math.sqrt(fx * fx + fy * fy + fz * fz) > WEARABLE_MAX_FORCE_N
            or math.sqrt(tx * tx + ty * ty + tz * tz) > WEARABLE_MAX_TORQUE_NM):
        return False
    at = _DEVICES_AT + 6 * device
    rotation = row[_ROTATION].reshape((3, 3))
    rate_map = row[_RATE_MAP].reshape((3, 3))
    lever = np.empty(3)
    for a in range(3):
        point[a] = row[9 + a] + row[at + a]
        lever[a] = point[a] - (row[9 + a] + rotation[a, 0] * pivot[0]
                               + rotation[a, 1] * pivot[1] + rotation[a, 2] * pivot[2])
    moment = _cross(lever, wrench[:3]) + wrench[3:]
    for a in range(3):
        generalized[a] += (rate_map[0, a] * moment[0] + rate_map[1, a] * moment[1]
                           + rate_map[2, a] * moment[2])
        total[a] += wrench[a]
        total[3 + a] += moment[a]
    return True


@numba.njit(cache=True, error_model="numpy")
def _wrist_setpoint(q, q_rate, tremor_torque, load, inertia, damping, stiffness, dt,
                    pivot_height, legs, scalars, last_angles, last_rates, setpoint,
                    weights, gravity):
    """Advance the virtual wrist one step and make the servo setpoint; compiled.

    I q'' + B q' + K q = tau_tremor + tau_device + tau_gravity(q) (semi-implicit Euler;
    ``weights`` (n, 4) the hand and the devices' masses and centres about the pivot,
    rig.wrist_gravity.wrist_gravity_torques), then the platform pose of the wrist angles about the
    pivot and its inverse kinematics (paper eqs 1-15). ``setpoint`` (3, 6) receives the
    previous step's angles, the rate toward the new ones and its change; returns whether
    every leg is feasible.
    """
    rotation = np.empty((3, 3))
    weight = np.zeros(3)
    if weights.shape[0]:
        kinematics.rotation_matrix(q[0], q[1], q[2], rotation)
        wrist_gravity_torques(q, rotation, weights, gravity, weight)
    for a in range(3):
        acceleration = (tremor_torque[a] + load[a] + weight[a] - damping[a] * q_rate[a]
                        - stiffness[a] * q[a]) / inertia[a]
        q_rate[a] = q_rate[a] + dt * acceleration
        q[a] = q[a] + dt * q_rate[a]
    kinematics.rotation_matrix(q[0], q[1], q[2], rotation)
    sines, cosines = np.empty(6), np.empty(6)
    faults = np.empty(6, dtype=np.uint8)
    feasible = kinematics.solve_legs(
        -pivot_height * rotation[0, 2], -pivot_height * rotation[1, 2],
        -pivot_height * rotation[2, 2] + pivot_height, rotation, legs, scalars, sines,
        cosines, faults)
    for i in range(6):
        angle = math.atan2(sines[i], cosines[i])
        rate = (angle - last_angles[i]) / dt
        setpoint[0, i] = last_angles[i]
        setpoint[1, i] = rate
        setpoint[2, i] = (rate - last_rates[i]) / dt
        last_angles[i], last_rates[i] = angle, rate
    return feasible


@numba.njit(cache=True, error_model="numpy")
def _sense_tool(state_row, previous_row, physics_hz, home_height, mounts, gravity,
                last_rates, imu_at, imu_line, imu_noise, imu_bias, imu_counter, row):
    """The devices' readings of a step into ``row``: _tool_readings of the state row
    after the last step (rig.physics.RigState; its twist's backward difference is the
    acceleration), then what their IMUs deliver (rig.device_imu.deliver). Compiled."""
    acceleration = np.empty(6)
    for a in range(6):
        acceleration[a] = (state_row[34 + a] - previous_row[34 + a]) * physics_hz
    _tool_readings(state_row[18:24], state_row[34:40], acceleration, last_rates, physics_hz,
                   home_height, mounts, gravity, row)
    device_imu.deliver(row, imu_at, imu_line, imu_noise, imu_bias, imu_counter)


# the virtual wrist's memory (_emulate_setpoint), one array: its angles and rates (0:6),
# the servo angles and rates of the last setpoint (6:18), the load applied at the last
# sensor sample (18:21) and the sums of squares of the sensor's model error (21:24) and of
# the applied loads (24:27)
_Q, _ERROR, _APPLIED, _MEMORY_SIZE = slice(0, 3), slice(21, 24), slice(24, 27), 27


@numba.njit(cache=True, error_model="numpy")
def _emulate_setpoint(k, state_row, previous_row, physics_hz, every, sensor_constants,
                      sensor_noise, sensor_line, sensor_counter, noiseless, memory, load,
                      tremor_torque, wrist, dt, pivot_height, legs, scalars, weights, gravity,
                      setpoint):
    """Emulate mode's step k after the devices: the load the virtual wrist feels (the
    devices' generalized torques ``load``, or with a sensor, ``every`` > 0, its held
    reading, rig.force_sensor.sample_step, and the model error's bookkeeping), then
    _wrist_setpoint with ``wrist`` = [inertia, damping, stiffness] and the wrist's
    ``memory`` (the layout above). Returns whether every leg is feasible. Compiled."""
    applied = load
    if every > 0:
        held = force_sensor.sample_step(k, every, state_row, previous_row, physics_hz,
                                        sensor_constants, sensor_noise, sensor_line,
                                        sensor_counter, noiseless)
        previous_load = memory[18:21]
        if k % every == 0 and k > 0:
            # the sample reflects the loads of the step just simulated
            for a in range(3):
                miss = noiseless[a] - previous_load[a]
                memory[21 + a] += miss * miss
                memory[24 + a] += previous_load[a] * previous_load[a]
        previous_load[:] = load
        applied = sensor_line[held, 6:]
    return _wrist_setpoint(memory[0:3], memory[3:6], tremor_torque, applied, wrist[0],
                           wrist[1], wrist[2], dt, pivot_height, legs, scalars,
                           memory[6:12], memory[12:18], setpoint, weights, gravity)


_NO_LOAD = np.zeros(3)


class _DeviceLoop:
    """Per-step glue: tool state -> devices -> loads on the tool and the virtual wrist.

    ``wrenches`` holds the devices' summed load of the steps of the current segment
    (:meth:`start_segment`); ``loaded`` says whether any step has pushed a load on the
    tool (the drive then carries it, rig.simulation)."""

    def __init__(self, world: RigWorld, devices: Sequence[Device], pivot_height: float,
                 steps: int, timeouts: Sequence[float] = ()) -> None:
        self.world = world
        self.devices = list(devices)
        self.timeouts = list(timeouts) + [DEFAULT_STEP_TIMEOUT_S] * (len(devices) - len(timeouts))
        self.pivot = np.array([0.0, 0.0, pivot_height])
        self.wrenches = np.zeros((0, 6))
        self.peak_torque = dict.fromkeys((d.name for d in self.devices), 0.0)
        self.peak_power = dict.fromkeys((d.name for d in self.devices), 0.0)
        self.tool = ToolState()
        self.loaded = False
        self._last_rates = np.zeros(3)
        self._mounts = np.array([np.asarray(d.mount_position, dtype=float)
                                 for d in self.devices]).reshape(-1, 3)
        self._row_size = _DEVICES_AT + 6 * len(self.devices)
        self._point = np.zeros(3)
        self.imu: DeviceImu | None = None  # the devices' IMU errors (rig.device_imu), set
        # by DeviceRun when there are devices
        self._imu_at = np.concatenate((np.arange(27, 30), *(
            np.arange(_DEVICES_AT + 6 * d + 3, _DEVICES_AT + 6 * d + 6)
            for d in range(len(self.devices))))).astype(np.int64)
        # per device: its index, itself, its name, its timeout and its IMU's slice of the row
        self._each = [(d, device, device.name, self.timeouts[d],
                       slice(_DEVICES_AT + 6 * d + 3, _DEVICES_AT + 6 * d + 6))
                      for d, device in enumerate(self.devices)]

    def start_segment(self, first_step: int, steps: int) -> None:
        """Steps [first_step, first_step + steps) come next."""
        self.wrenches = np.zeros((steps, 6))
        if self.imu is not None:
            self.imu.prepare(first_step + steps)

    def peaks(self) -> dict[str, dict[str, float]]:
        """Each device's peak torque (N m) and power (W) over the run."""
        return {name: {"peak_torque_nm": self.peak_torque[name],
                       "peak_power_w": self.peak_power[name]} for name in self.peak_torque}

    def tool_state(self, state: RigState) -> np.ndarray:
        """The devices' view of the step (``self.tool``, whose arrays are new each step);
        returns the row they are views of."""
        row = np.empty(self._row_size)
        world, imu = self.world, self.imu
        current, previous = state._row, state._previous
        _sense_tool(current, current if previous is None else previous, world.physics_hz,
                    world.geometry.home_height, self._mounts, world.gravity, self._last_rates,
                    self._imu_at, imu.line, imu.noise, imu.bias, imu.counter, row)
        tool = self.tool
        tool.time = state.time
        tool.wrist_angles = row[_ANGLES]
        tool.wrist_rates = row[_RATES]
        tool.wrist_accelerations = row[_ACCELERATIONS]
        tool.position = row[_POSITION]
        tool.rotation = row[_ROTATION].reshape(3, 3)
        tool.twist = row[_TWIST]
        tool.imu_angular_rate = row[_IMU_RATE]
        return row

    def loads(self, k: int, state: RigState) -> np.ndarray:
        """Push every device's load onto the tool (step k of the segment); returns the
        generalized wrist torques."""
        # (this runs every physics step: the per-device constants are bound once, the
        # plug-in calls go through rig.plugins.step_call, and the push in floats)
        if not self.devices:  # nothing senses the tool: its readings are not formed
            return _NO_LOAD
        row = self.tool_state(state)
        tool = self.tool
        generalized = np.zeros(3)
        total = self.wrenches[k]
        point, pivot, world = self._point, self.pivot, self.world
        time, dt = state.time, world.dt
        push, peak_torque, peak_power = world.push_tool_floats, self.peak_torque, \
            self.peak_power
        for d, device, name, timeout, imu in self._each:
            tool.imu_specific_force = row[imu]
            wrench = step_call(name, "wrench()", timeout, time, _as_wrench, device, tool, dt)
            if wrench.shape != (6,) or not _add_device_load(wrench, row, d, pivot,
                                                             generalized, total, point):
                raise PluginError(f"plug-in {name!r} returned "
                                  f"{check_wrench(wrench) or 'a non-finite or malformed load'}"
                                  f" at t = {time:.4f} s")
            fx, fy, fz, tx, ty, tz = wrench.tolist()
            push([fx, fy, fz], [tx, ty, tz], point.tolist())
            figures = step_call(name, "telemetry()", timeout, time, _telemetry, device)
            torque, power = abs(figures.get("torque_nm", 0.0)), abs(figures.get("power_w", 0.0))
            if torque > peak_torque[name]:
                peak_torque[name] = torque
            if power > peak_power[name]:
                peak_power[name] = power
        if not self.loaded:
            self.loaded = bool(world.tool_load.any())
        return generalized


def _as_wrench(device: Device, tool: ToolState, dt: float) -> np.ndarray:
    return np.asarray(device.wrench(tool, dt), dtype=float)


def _telemetry(device: Device) -> dict[str, float]:
    figures = device.telemetry()
    if isinstance(figures, dict):  # (a loop: a generator costs more, every step)
        for value in figures.values():
            if not (isinstance(value, (int, float)) and math.isfinite(value)):
                break
        else:
            return figures
    raise TypeError(f"telemetry() must return a dict of finite numbers, got "
                    f"{type(figures).__name__}")


class DeviceRun:
    """A run with devices, or in emulate mode, set up once (the devices attached, the
    virtual wrist, the force sensor and the checks of rig.emulate_limits) and simulated
    segment by segment (:meth:`segment`), so that its memory does not grow with its
    duration (rig.run_stream). One segment of the whole command is
    `simulate_with_devices`.

    ``steps`` is the run's number of physics steps.
    """

    def __init__(self, world: RigWorld, drive: ServoDrive, devices: Sequence[Device],
                 scenario: Any, steps: int) -> None:
        self.world, self.drive, self.scenario, self.steps = world, drive, scenario, steps
        pivot_height = scenario.replay.pivot_height_mm * 1e-3
        self.pivot_height = pivot_height
        timeouts = [getattr(spec, "step_timeout_s", DEFAULT_STEP_TIMEOUT_S)
                    for spec in scenario.devices][:len(devices)]
        for device, timeout in zip(devices, timeouts, strict=False):
            guarded_call(device.name, "attach()", device.attach, world, timeout_s=timeout)
        loop = _DeviceLoop(world, devices, pivot_height, steps, timeouts)
        if devices:
            loop.imu = DeviceImu(_imu_settings(scenario), len(devices), world.physics_hz,
                                 steps)
        self.loop = loop
        self.emulate = scenario.mode == "emulate"
        self.first_step = 0
        if not self.emulate:
            return
        wrist = wrist_from_spec(scenario.wrist)
        self.wrist = wrist
        self.coupling = _coupling(scenario)
        self.inertia = wrist.inertia + _rigid_axis_inertia(devices, loop.pivot)
        self._wrist = np.stack((self.inertia, wrist.damping, wrist.stiffness))
        self.hand = _hand_weight(scenario)
        weights = np.array([self.hand] + [_device_weight(device, loop.pivot)
                                          for device in devices]).reshape(-1, 4)
        if not np.any(world.gravity) or not np.any(weights[:, 0]):
            weights = np.zeros((0, 4))
        self.weights = weights
        self.legs, self.scalars = kinematics.leg_constants(world.geometry)
        self.memory = np.zeros(_MEMORY_SIZE)
        self.sensor: ForceSensor | None = None
        delay_steps = 1  # the tool state is measured after the last step (the rig measured
        # at the threshold of instability: 0.3-0.4 N m s of gyroscopic momentum against
        # the 0.25 this delay predicts, tests/emulate_limits_test.py)
        if self.coupling["coupling"] == "sensor":
            sensor = _force_sensor(world, devices, scenario, loop.pivot, steps, self.coupling)
            delay_steps += sensor.every * sensor.settings.samples_of_latency() \
                + sensor.every - 1
            self.sensor = sensor
        # what the numerics cannot hold is refused before the first step (rig.emulate_limits)
        check_rate_coupling(devices, self.inertia, wrist.damping, wrist.stiffness,
                            loop.pivot, world.dt, delay_steps, "emulate")
        self.hold = _wearer_hold(self.coupling, wrist.stiffness, world.dt, weights,
                                 world.gravity)
        if self.hold is None:  # held by its passive stiffness alone, the wrist bears the sag
            check_weight_holds(world.geometry, wrist.stiffness, weights[1:], world.gravity,
                               pivot_height, "emulate")
        self._setpoint = np.empty((3, 6))
        self._no_sensor = (np.zeros(28), np.zeros((1, 6)), np.zeros((1, 9)),
                           np.zeros(2, dtype=np.int64), np.zeros(3))

    def segment(self, command: ReplayCommand, reference: np.ndarray, reference_first: int,
                *, on_step: StepObserver | None = None) -> tuple[SimulationRecord, np.ndarray]:
        """Simulate the next ``command.t.size`` steps of the run (the command's rows
        from step ``first_step`` on). In emulate mode ``reference`` holds the input's
        reference angles (on the command's grid) of steps ``reference_first ...``, at
        least two steps on either side of the segment where the run has them (for the
        tremor torque's finite differences). Returns the segment's record and the
        devices' summed load per step, (n, 6): force (N) and moment about the wrist
        pivot (N m), base frame."""
        first, steps = self.first_step, command.t.size
        loop = self.loop
        loop.start_segment(first, steps)
        loaded = loop.loaded
        if not self.emulate:
            record = simulate(self.world, self.drive, command.trajectory, on_step=on_step,
                              before_step=loop.loads, loaded=loaded)
            self.first_step += steps
            return record, loop.wrenches
        tremor_torque = self._tremor_torque(reference, reference_first, first, steps)
        if self.sensor is not None:
            self.sensor.prepare(first + steps)
        world = self.world
        sensor_arrays = self._no_sensor if self.sensor is None else (
            self.sensor.constants, self.sensor.noise, self.sensor.line,
            self.sensor.counter, self.sensor.noiseless)
        every = 0 if self.sensor is None else self.sensor.every
        wrist, memory, made = self._wrist, self.memory, self._setpoint
        physics_hz, dt, pivot_height = world.physics_hz, world.dt, self.pivot_height
        legs, scalars, weights, gravity = self.legs, self.scalars, self.weights, world.gravity
        loads = loop.loads
        constants, noise, line, counter, noiseless = sensor_arrays
        hold, sensed_angles = self.hold, memory[_Q]
        intended = reference[first - reference_first:]

        def setpoint(k: int, state: RigState) -> np.ndarray:
            # the virtual wrist advances to the step's end; the drive takes the setpoint at
            # the step's start with its rate (rig.simulation), so it is given the wrist's
            # previous pose and the rate toward the new one
            load = loads(k, state)
            current, previous = state._row, state._previous
            torque = tremor_torque[k]
            if hold is not None:  # the wearer's slow hold on the sensed posture
                torque = torque + hold.torque(intended[k], sensed_angles)
            if not _emulate_setpoint(first + k, current,
                                     current if previous is None else previous, physics_hz,
                                     every, constants, noise, line, counter, noiseless,
                                     memory, load, torque, wrist, dt, pivot_height,
                                     legs, scalars, weights, gravity, made):
                self._left_workspace(float(command.t[k]))
            return made

        record = simulate(world, self.drive, command.trajectory, on_step=on_step,
                          setpoint_source=setpoint, loaded=loaded)
        self.first_step += steps
        return record, loop.wrenches

    def _tremor_torque(self, reference: np.ndarray, reference_first: int, first: int,
                       steps: int) -> np.ndarray:
        """tau_tremor of steps [first, first + steps): the inverse dynamics of the input
        along the reference, less the hand's weight along it (the patient's muscles hold
        it, so that with no device the input is reproduced). The rates and accelerations
        are ``np.gradient``'s of the whole run's reference (central, one-sided at the
        run's ends), formed from the segment and its neighbours."""
        wrist, dt = self.wrist, self.world.dt
        rates = np.gradient(reference, dt, axis=0)
        accelerations = np.gradient(rates, dt, axis=0)
        rows = slice(first - reference_first, first - reference_first + steps)
        along = reference[rows]
        torque = (wrist.inertia * accelerations[rows] + wrist.damping * rates[rows]
                  + wrist.stiffness * along)
        if self.weights.shape[0]:
            torque -= _hand_gravity_along(along, self.hand, self.world.gravity)
        return torque

    def _left_workspace(self, time: float) -> None:
        q = self.memory[_Q]
        solution = kinematics.inverse(self.world.geometry,
                                      poses_about_pivot(q, self.pivot_height))
        leg = int(np.argmax(solution.faults[0] != 0))
        axis = AXES[int(np.argmax(np.abs(q)))]
        raise KinematicsError(
            f"t = {time:.3f} s: the virtual wrist left the workspace (largest axis {axis}, "
            f"{math.degrees(float(np.abs(q).max())):.2f} deg; leg {leg + 1}: "
            f"{solution.why(0, leg)})")

    def peaks(self) -> dict[str, dict[str, float]]:
        """Each device's peak torque (N m) and power (W) so far."""
        return self.loop.peaks()

    def report(self) -> dict[str, Any]:
        """What metrics.json records of emulate mode's coupling (rig.emulate._emulate_report);
        empty for a replay."""
        if not self.emulate:
            return {}
        report = _emulate_report(self.coupling, self.wrist, self.inertia, self.hand,
                                 self.weights, self.sensor, self.memory[_ERROR],
                                 self.memory[_APPLIED])
        if self.hold is not None:
            report["wearer"] = self.hold.report()
        return report


def simulate_with_devices(
    world: RigWorld,
    drive: ServoDrive,
    command: ReplayCommand,
    devices: Sequence[Device],
    scenario: Any,
    *,
    on_step: StepObserver | None = None,
    report: dict[str, Any] | None = None,
) -> tuple[SimulationRecord, np.ndarray, dict[str, dict[str, float]]]:
    """Run replay with devices, or emulate mode (with or without devices), whole.

    Returns the record, the devices' summed load per step, (N, 6): force (N) and moment
    about the wrist pivot (N m), base frame, and each device's peak torque and power.
    In emulate mode ``report``, optional, receives what metrics.json records of the
    coupling (rig.emulate._emulate_report). The devices' calls run under the step
    watchdog (rig.plugins.step_watchdog).
    """
    with step_watchdog():
        run = DeviceRun(world, drive, devices, scenario, command.t.size)
        record, wrenches = run.segment(command, command.reference, 0, on_step=on_step)
    if report is not None:
        report.update(run.report())
    return record, wrenches, run.peaks()


def _wearer_hold(coupling: dict[str, Any], stiffness: np.ndarray, dt: float,
                 weights: np.ndarray, gravity: np.ndarray) -> WearerHold | None:
    """The wearer's postural control (rig.postural_control), None when it is off; held at
    the start, it begins in the steady state of holding the devices' weight at home."""
    settings = hold_from_spec(coupling.get("wearer"))
    if settings is None:
        return None
    start = None
    if settings.held_at_start and weights.shape[0] > 1:
        start = np.zeros(3)
        wrist_gravity_torques(np.zeros(3), np.eye(3), weights[1:], gravity, start)
        start = -start
    return WearerHold(settings, stiffness, dt, start)


def _imu_settings(scenario: Any) -> ImuSettings:
    """The scenario's ``device_imu`` block (the defaults when it has none)."""
    spec = getattr(scenario, "device_imu", None)
    if spec is None:
        return ImuSettings(seed=int(getattr(scenario, "seed", 0)))
    return ImuSettings(math.radians(spec.gyro_noise_dps), spec.accel_noise_mps2,
                       math.radians(spec.gyro_bias_range_dps), spec.accel_bias_range_mps2,
                       spec.latency_s, int(getattr(scenario, "seed", 0)) + 1)


def _coupling(scenario: Any) -> dict[str, Any]:
    """The scenario's ``emulate`` block as plain values (defaults when it has none)."""
    spec = getattr(scenario, "emulate", None)
    if spec is None:
        from rig.scenario import EmulateSpec

        spec = EmulateSpec(coupling="ideal")
    return spec.model_dump()


def _hand_weight(scenario: Any) -> list[float]:
    """The virtual hand as a point weight [mass, centre from the pivot (tool frame)]."""
    values = _coupling(scenario)
    return [values["hand_mass_kg"], 0.0, 0.0, values["hand_centre_mm"] * 1e-3]


def _device_weight(device: Device, pivot: np.ndarray) -> list[float]:
    body = device_body(device)
    return [body.mass, *(body.centre - pivot).tolist()]


def _hand_gravity_along(reference: np.ndarray, hand: list[float],
                        gravity: np.ndarray) -> np.ndarray:
    """The hand's generalized gravity torques (N, 3) along the wrist angles (N, 3)."""
    rotations = kinematics.rotation_matrices(reference[:, 0], reference[:, 1],
                                             reference[:, 2])
    arm = rotations @ np.asarray(hand[1:])
    moment = np.cross(arm, hand[0] * gravity)
    ct, st = np.cos(reference[:, 1]), np.sin(reference[:, 1])
    cp, sp = np.cos(reference[:, 2]), np.sin(reference[:, 2])
    return np.stack([cp * ct * moment[:, 0] + sp * ct * moment[:, 1] - st * moment[:, 2],
                     -sp * moment[:, 0] + cp * moment[:, 1], moment[:, 2]], axis=1)


def _force_sensor(world: RigWorld, devices: Sequence[Device], scenario: Any,
                  pivot: np.ndarray, steps: int, coupling: dict[str, Any]) -> ForceSensor:
    """The force/torque sensor of the scenario, with its model of what it carries: the
    tool (its mass scaled by ``tool_model_mass_scale``) and the devices' rigid bodies."""
    spec = coupling["force_sensor"]

    def axes(value: Any) -> list[float]:
        return np.broadcast_to(np.asarray(value, dtype=float), (3,)).tolist()

    settings = ForceSensorSettings(
        rate_hz=spec["rate_hz"], latency_s=spec["latency_s"],
        noise=tuple(axes(spec["force_noise_n"]) + axes(spec["torque_noise_nm"])),
        bias=tuple(axes(spec["force_bias_n"]) + axes(spec["torque_bias_nm"])),
        seed=int(getattr(scenario, "seed", 0)))
    tool = tool_inertia(world.geometry)
    scale = coupling["tool_model_mass_scale"]
    tool = BodyInertia(tool.mass * scale, tool.centre, tool.tensor * scale)
    model = combine_bodies([tool] + [device_body(device) for device in devices])
    return ForceSensor(settings, world.physics_hz, model, tool_inertia(world.geometry).centre,
                       pivot, world.gravity, steps)


def _emulate_report(coupling: dict[str, Any], wrist: VirtualWrist, inertia: np.ndarray,
                    hand: list[float], weights: np.ndarray, sensor: ForceSensor | None,
                    error: np.ndarray, applied_squares: np.ndarray) -> dict[str, Any]:
    """What metrics.json records of emulate mode: the coupling, the virtual wrist (its
    own and its total inertia), the hand's weight, and for the sensor its settings and
    the compensation's error (RMS of sensed less applied device torques, per axis)."""
    report: dict[str, Any] = {
        "coupling": coupling["coupling"],
        "wrist": {"inertia_kgm2": wrist.inertia.tolist(),
                  "inertia_with_devices_kgm2": inertia.tolist(),
                  "damping_nms_per_rad": wrist.damping.tolist(),
                  "stiffness_nm_per_rad": wrist.stiffness.tolist()},
        "hand": {"mass_kg": hand[0], "centre_mm": 1e3 * hand[3],
                 "weight_included": bool(weights.shape[0])},
    }
    if sensor is not None:
        samples = max(1, sensor._sample - 1)
        report["force_sensor"] = {**coupling["force_sensor"],
                                  "tool_model_mass_scale": coupling["tool_model_mass_scale"]}
        report["sensor_model_error_nm"] = dict(zip(AXES, np.sqrt(error / samples).tolist(),
                                                   strict=True))
        report["device_torque_rms_nm"] = dict(zip(
            AXES, np.sqrt(applied_squares / samples).tolist(), strict=True))
    return report
