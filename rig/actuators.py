"""Servo drives: the paper's DC motor under PID, and an ideal (stiff) motor.

Both are pure numerics: each physics step the world hands a drive the servo angles and
rates, the setpoint and its rate, and the drive returns the six joint torques that the
world applies with ``TORQUE_CONTROL``.

Why the drives are implicit. With the paper's motor and gains (Table 2), the derivative
action and the back-EMF damp each servo with about 1.7 N m s/rad against a servo-space
inertia of about 1e-4 kg m^2: a mechanical time constant of tens of microseconds, far
below a 1 ms physics step. An explicit torque computed from the state at the start of
the step would blow up. Each drive therefore writes its torque law as
``tau = a - C w'`` (affine in the end-of-step rates w', C diagonal and positive) and the
step solves the linear servo dynamics ``M w' = M w + dt tau`` over the step exactly, with
the matrix exponential of ``-dt M^-1 C`` and the analytic servo-space inertia M of
rig.dynamics. The applied torque is the constant torque that gives the rig that exact
velocity change. Gravity and the other slow forces stay explicit (they act through
PyBullet, not through this solve).

The motor's electrical time constant L/R (1.2 us for Table 2) is even shorter: over a
1 ms step the current settles to its quasi-static value (V - k_e n w)/R within
exp(-833), so the current is computed quasi-statically; see ``DCMotor``.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass

import numba
import numpy as np

from rig.control import PAPER_PID, PidGains
from rig.rows import row_field

__all__ = [
    "DCMotor",
    "DCMotorDrive",
    "DriveTelemetry",
    "IdealDrive",
    "ServoDrive",
]


@dataclass(frozen=True)
class DCMotor:
    """A brushed DC motor behind a gear; defaults are the paper's Table 2.

    Parameters
    ----------
    resistance, inductance
        Armature R_a (ohm) and L_a (H).
    torque_constant
        K_t, N m/A; the back-EMF constant k_e equals it in SI units.
    rotor_inertia, rotor_damping
        J (kg m^2) and b (N m s/rad), at the motor shaft.
    gear_ratio
        n: the motor turns n times for one turn of the horn.
    supply_voltage
        The largest |V| the driver can apply, V (default 12 V).
    """

    resistance: float = 1.0012
    inductance: float = 1.201e-6
    torque_constant: float = 0.0208
    rotor_inertia: float = 0.42e-9
    rotor_damping: float = 0.82e-11
    gear_ratio: float = 10.0
    supply_voltage: float = 12.0

    def __post_init__(self) -> None:
        for name in ("resistance", "inductance", "torque_constant", "gear_ratio",
                     "supply_voltage"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"motor: {name} must be > 0, got {value!r}")
        for name in ("rotor_inertia", "rotor_damping"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f"motor: {name} must be >= 0, got {value!r}")

    @property
    def electrical_time_constant(self) -> float:
        """L_a / R_a, s."""
        return self.inductance / self.resistance

    @property
    def torque_per_volt(self) -> float:
        """Output torque per applied volt at stall, n K_t / R_a, N m/V."""
        return self.gear_ratio * self.torque_constant / self.resistance

    @property
    def output_damping(self) -> float:
        """Back-EMF plus rotor damping seen at the horn, n^2 (K_t k_e / R_a + b), N m s/rad."""
        n = self.gear_ratio
        return n * n * (self.torque_constant**2 / self.resistance + self.rotor_damping)

    @property
    def reflected_inertia(self) -> float:
        """Rotor inertia seen at the horn, n^2 J, kg m^2."""
        return self.gear_ratio**2 * self.rotor_inertia

    @property
    def stall_torque(self) -> float:
        """Output torque at the supply voltage and zero speed, N m."""
        return self.torque_per_volt * self.supply_voltage

    @property
    def no_load_speed(self) -> float:
        """Horn speed at the supply voltage with no load, rad/s."""
        return self.supply_voltage * self.torque_per_volt / self.output_damping

    def current(self, voltage: np.ndarray, speed: np.ndarray) -> np.ndarray:
        """Quasi-static armature current (V - k_e n w) / R_a, A, for horn speed w."""
        back_emf = self.torque_constant * self.gear_ratio * np.asarray(speed)
        return (np.asarray(voltage) - back_emf) / self.resistance

    def torque(self, voltage: np.ndarray, speed: np.ndarray) -> np.ndarray:
        """Torque at the horn, n (K_t i - b n w), N m (rotor inertia excluded)."""
        n = self.gear_ratio
        return n * (self.torque_constant * self.current(voltage, speed)
                    - self.rotor_damping * n * np.asarray(speed))

    def response(
        self, times: np.ndarray, voltage: np.ndarray, load_inertia: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """Horn speed and current of the motor driving a pure inertia, sampled at ``times``.

        The current is quasi-static (class docstring); the mechanics, (J_load + n^2 J) w' =
        k_m V - c w, are integrated exactly for a voltage linear between samples. For
        checking the motor equations against a fine-step reference of the R-L model.
        """
        times = np.asarray(times, dtype=float)
        voltage = np.asarray(voltage, dtype=float)
        damping = self.output_damping
        time_constant = (load_inertia + self.reflected_inertia) / damping
        gain = self.torque_per_volt / damping
        speed = np.zeros_like(times)
        for k in range(1, times.size):
            dt = times[k] - times[k - 1]
            slope = (voltage[k] - voltage[k - 1]) / dt
            decay = math.exp(-dt / time_constant)
            speed[k] = decay * speed[k - 1] + gain * (
                voltage[k] - slope * time_constant
                - decay * (voltage[k - 1] - slope * time_constant)
            )
        return speed, self.current(voltage, speed)


class DriveTelemetry:
    """What the six servo drives did on the last step (SI units, each shape (6,)).

    The fields are views of :attr:`row`, [torque, voltage, current, power] (24,).
    """

    __slots__ = ("row",)

    torque = row_field("row", slice(0, 6), "Joint torque, N m.")
    voltage = row_field("row", slice(6, 12), "Motor voltage, V.")
    current = row_field("row", slice(12, 18), "Armature current, A.")
    power = row_field("row", slice(18, 24), "Electrical power V i, W (the ideal drive: tau w).")

    def __init__(
        self,
        torque: np.ndarray | None = None,
        voltage: np.ndarray | None = None,
        current: np.ndarray | None = None,
        power: np.ndarray | None = None,
    ) -> None:
        self.row = np.zeros(24)
        for where, value in enumerate((torque, voltage, current, power)):
            if value is not None:
                self.row[6 * where:6 * where + 6] = value

    @classmethod
    def of_row(cls, row: np.ndarray) -> DriveTelemetry:
        """Telemetry whose fields are views of ``row`` (24,), not copied."""
        telemetry = cls.__new__(cls)
        telemetry.row = row
        return telemetry

    def __repr__(self) -> str:
        return (f"DriveTelemetry(torque={self.torque!r}, voltage={self.voltage!r}, "
                f"current={self.current!r}, power={self.power!r})")


class ServoDrive(ABC):
    """Base of the six-servo drives: holds the servo-space inertia and its propagator."""

    kind = "drive"
    wants_feedforward = False  # asks the servo loop for gravity + inertia feed-forward torque

    def __init__(self, dt: float) -> None:
        if not (math.isfinite(dt) and dt > 0.0):
            raise ValueError(f"drive: time step must be > 0, got {dt!r}")
        self.dt = dt
        self.telemetry = DriveTelemetry()
        self._mass_matrix = np.eye(6)
        self._steps: dict[bytes, tuple[np.ndarray, np.ndarray]] = {}

    def set_mass_matrix(self, mass_matrix: np.ndarray) -> None:
        """The servo-space inertia (6, 6) at the current configuration."""
        self._mass_matrix = np.array(mass_matrix, dtype=float)
        self._steps.clear()

    def _step_maps(self, damping: np.ndarray, key: bytes) -> tuple[np.ndarray, np.ndarray]:
        """(Phi, G) for a damping: w' = w_inf + Phi (w - w_inf), tau = G (w - w_inf)."""
        maps = self._steps.get(key)
        if maps is None:
            # expm(-dt M^-1 C) through the symmetric C^1/2 M^-1 C^1/2 = V L V^T
            root = np.sqrt(damping)
            symmetric = root[:, None] * np.linalg.inv(self._mass_matrix) * root[None, :]
            eigenvalues, vectors = np.linalg.eigh(0.5 * (symmetric + symmetric.T))
            decay = vectors * np.exp(-self.dt * eigenvalues)[None, :] @ vectors.T
            propagator = decay / root[:, None] * root[None, :]
            gain = self._mass_matrix @ (propagator - np.eye(6)) / self.dt
            maps = (propagator, gain)
            self._steps[key] = maps
        return maps

    def _solve(
        self, rates: np.ndarray, drive: np.ndarray, damping: np.ndarray, key: bytes
    ) -> tuple[np.ndarray, np.ndarray]:
        """Torques of tau = drive - damping w' over the step, and the end-of-step rates."""
        propagator, gain = self._step_maps(damping, key)
        offset = rates - drive / damping
        return gain @ offset, rates + (propagator @ offset - offset)

    def reset(self, angles: np.ndarray) -> None:
        """Start from rest at ``angles``."""
        self.telemetry = DriveTelemetry()

    @abstractmethod
    def torques(
        self,
        angles: np.ndarray,
        rates: np.ndarray,
        setpoint: np.ndarray,
        setpoint_rate: np.ndarray,
        feedforward: np.ndarray | None = None,
    ) -> np.ndarray:
        """Joint torques for the coming step (6,), N m, from the state at its start."""


class IdealDrive(ServoDrive):
    """The paper's ideal motor: follows the setpoint, reports what torque that took.

    A stiff PD (natural frequency ``bandwidth_hz``, critically damped on the servo-space
    inertia's diagonal) plus the feed-forward torque the caller supplies (static gravity
    and trajectory inertia), solved implicitly. No voltage or current limit: the
    telemetry's torque, speed and power are the motor requirements.
    """

    kind = "ideal"

    def __init__(self, dt: float, bandwidth_hz: float = 150.0, feedforward: bool = True) -> None:
        super().__init__(dt)
        if not (math.isfinite(bandwidth_hz) and bandwidth_hz > 0.0):
            raise ValueError(f"ideal drive: bandwidth_hz must be > 0, got {bandwidth_hz!r}")
        self.bandwidth_hz = bandwidth_hz
        self.wants_feedforward = feedforward

    def torques(self, angles, rates, setpoint, setpoint_rate, feedforward=None):
        omega = 2.0 * math.pi * self.bandwidth_hz
        inertia = np.diag(self._mass_matrix)
        stiffness = inertia * omega * omega
        damping = 2.0 * inertia * omega
        # tau = K (s - q') + D (s' - w') + ff, with q' = q + dt w'
        total_damping = damping + self.dt * stiffness
        # the setpoint is the value at the step's start: advance it to the step's end
        drive = stiffness * (setpoint + self.dt * setpoint_rate - angles) + damping * setpoint_rate
        if feedforward is not None:
            drive = drive + feedforward
        torque, end_rates = self._solve(rates, drive, total_damping, b"pd")
        self.telemetry = DriveTelemetry.of_row(
            np.concatenate((torque, np.zeros(12), torque * end_rates))
        )
        return torque


class DCMotorDrive(ServoDrive):
    """The paper's servo: a DC motor (Table 2) whose voltage a PID sets (Kp 20, Ki 4, Kd 8).

    Per servo, e = setpoint - angle and V = Kp e + Ki int e + D, with the derivative
    filtered, D = Kd s / (Tf s + 1) e (backward Euler), and V limited to the supply.
    Anti-windup: the integral does not grow while the voltage is saturated in the
    direction of the error (conditional integration). The voltage and the motor torque
    n K_t (V - k_e n w') / R_a are evaluated at the end of the step (w'), which makes the
    law affine in w' and lets the step be solved exactly (module docstring).
    """

    kind = "dc_motor"

    def __init__(
        self, dt: float, motor: DCMotor | None = None, gains: PidGains = PAPER_PID,
        feedforward: bool = False,
    ) -> None:
        super().__init__(dt)
        self.motor = motor or DCMotor()
        self.gains = gains
        # with feed-forward, the servo loop supplies the torque the known trajectory needs
        # (gravity + M s''); the drive adds the voltage for it and for the back-EMF of
        # the setpoint rate, V_ff = (tau_ff + c s') / k_m, to the PID's voltage
        self.wants_feedforward = feedforward
        self._no_feedforward = np.zeros(6)
        tf = gains.derivative_filter_s
        self._beta = tf / (tf + dt)
        self._gamma = gains.kd / (tf + dt)
        self._fused: np.ndarray | None = None
        self._fused_constant: tuple[np.ndarray, ...] | None = None
        self._fused_template = np.zeros((36, 48))  # the mass-free rows, filled once
        self.reset(np.zeros(6))

    def reset(self, angles: np.ndarray) -> None:
        super().reset(angles)
        self._pid = np.zeros(18)  # [filtered derivative, integral, last error]
        self._saturated = np.zeros(6)
        self._any_saturated = False

    def set_mass_matrix(self, mass_matrix: np.ndarray) -> None:
        super().set_mass_matrix(mass_matrix)
        self._fused = None

    def _fused_map(self) -> np.ndarray:
        """The unsaturated step as one linear map, (36, 48).

        Input [angles, rates, setpoint, setpoint rate, derivative, integral, last error,
        feed-forward voltage] (48);
        output [derivative, integral, last error (the new PID states), torque, voltage,
        current]. With no servo saturated and none winding up, every line of
        :meth:`_saturating_torques` is linear in the input; only the torque, voltage and
        current rows depend on the mass matrix, and only they are rewritten when it changes.
        """
        if self._fused_constant is None:
            states, v0, offset, rates, damping = self._mass_free_maps()
            self._fused_constant = v0, offset, rates, damping
            self._fused_template[:18] = states
        v0, offset, rates, damping = self._fused_constant
        fused = self._fused_template.copy()
        motor = self.motor
        _mass_dependent_rows(
            self._mass_matrix, offset, v0, rates, damping[0], self.dt,
            (self.gains.kp + self._gamma) * self.dt, motor.torque_constant * motor.gear_ratio,
            motor.resistance, fused[18:],
        )
        return fused

    def _mass_free_maps(self) -> tuple[np.ndarray, ...]:
        """The parts of :meth:`_fused_map` that do not depend on the mass matrix: new PID
        states (18, 48), V0, offset w - w_inf and w (6, 48 each), and the damping (6,)."""
        dt, gains, motor = self.dt, self.gains, self.motor
        beta, gamma, km = self._beta, self._gamma, motor.torque_per_volt
        damping = np.full(6, motor.output_damping + km * (gains.kp + gamma) * dt)
        q, w, s, setpoint_rate, d, i, e_last, v_ff = np.eye(48).reshape(8, 6, 48)
        error = s - q
        derivative = beta * d + gamma * (error - e_last)
        integral = i + dt * error
        # the setpoint is the value at the step's start (rig.simulation): advance it by its
        # rate to the step's end
        v0 = ((gains.kp + gamma) * (error + dt * setpoint_rate) + gains.ki * integral
              + beta * derivative - gamma * error + v_ff)
        offset = w - (km / damping)[:, None] * v0
        return np.vstack([derivative, integral, error]), v0, offset, w, damping

    def _feedforward_voltage(self, setpoint_rate, feedforward) -> np.ndarray:
        if feedforward is None or not self.wants_feedforward:
            return self._no_feedforward
        motor = self.motor
        return (feedforward + motor.output_damping * setpoint_rate) / motor.torque_per_volt

    def torques(self, angles, rates, setpoint, setpoint_rate, feedforward=None):
        v_ff = self._feedforward_voltage(setpoint_rate, feedforward)
        if not self._any_saturated:
            # fast path: one product for the whole step, kept if no voltage saturates
            if self._fused is None:
                self._fused = self._fused_map()
            out = np.empty(42)
            if _fused_step(self._fused, angles, rates, setpoint, setpoint_rate, self._pid,
                           v_ff, self.motor.supply_voltage, out):
                self._pid = out[:18]
                self.telemetry = DriveTelemetry.of_row(out[18:])
                return out[18:24]
        return self._saturating_torques(angles, rates, setpoint, setpoint_rate, v_ff)

    def _saturating_torques(self, angles, rates, setpoint, setpoint_rate,
                            v_ff: np.ndarray) -> np.ndarray:
        """The step solved servo by servo, with the voltage limit and anti-windup."""
        dt, gains, motor = self.dt, self.gains, self.motor
        derivative, integral, last_error = self._pid[:6], self._pid[6:12], self._pid[12:]
        error = setpoint - angles
        # the step's states, from the measured error at its start
        derivative = self._beta * derivative + self._gamma * (error - last_error)
        winding_up = self._saturated * error > 0.0
        integral = np.where(winding_up, integral, integral + error * dt)
        self._pid = np.concatenate((derivative, integral, error))
        # end-of-step voltage V' = V0 - G w' for the error predicted at the step's end
        # (setpoint advanced by its rate, angle by q + dt w')
        predicted = error + dt * setpoint_rate
        v0 = (gains.kp + self._gamma) * predicted + gains.ki * integral + (
            self._beta * derivative - self._gamma * error
        ) + v_ff
        gain_on_rate = (gains.kp + self._gamma) * dt
        km = motor.torque_per_volt
        limit = motor.supply_voltage
        saturation = np.zeros(6)
        for _ in range(3):
            free = saturation == 0.0
            drive = np.where(free, km * v0, km * limit * saturation)
            damping = motor.output_damping + np.where(free, km * gain_on_rate, 0.0)
            torque, end_rates = self._solve(rates, drive, damping, saturation.tobytes())
            voltage = np.where(free, v0 - gain_on_rate * end_rates, limit * saturation)
            new_saturation = np.where(
                np.abs(voltage) > limit, np.sign(voltage), np.where(free, 0.0, saturation)
            )
            if np.array_equal(new_saturation, saturation):
                break
            saturation = new_saturation
        self._saturated = saturation
        self._any_saturated = bool(saturation.any())
        current = motor.current(voltage, end_rates)
        self.telemetry = DriveTelemetry.of_row(
            np.concatenate((torque, voltage, current, voltage * current))
        )
        return torque


# Compiled kernels of DCMotorDrive: they run every physics step (the step) or every
# inertia refresh (the rows), on arrays of 6 to 48 numbers, where numpy's per-call
# overhead costs more than the arithmetic.


@numba.njit(cache=True, error_model="numpy")
def _fused_step(fused, angles, rates, setpoint, setpoint_rate, pid, v_ff, limit, out) -> bool:
    """out[:36] = fused @ [angles, rates, setpoint, setpoint_rate, pid, v_ff] and
    out[36:] = voltage * current; False (out unusable) if a voltage passes +/-limit or is
    not a number."""
    inputs = np.empty(48)
    inputs[:6], inputs[6:12], inputs[12:18] = angles, rates, setpoint
    inputs[18:24], inputs[24:42], inputs[42:] = setpoint_rate, pid, v_ff
    for row in range(36):
        total = 0.0
        for i in range(48):
            total += fused[row, i] * inputs[i]
        out[row] = total
    for i in range(24, 30):
        if not (-limit <= out[i] <= limit):
            return False
    for i in range(6):
        out[36 + i] = out[24 + i] * out[30 + i]
    return True


@numba.njit(cache=True, error_model="numpy")
def _mass_dependent_rows(mass, offset, v0, rates, damping, dt, voltage_per_rate,
                         back_emf_per_rate, resistance, rows) -> None:
    """Torque, voltage and current rows (18, 48) of the fused map for a mass matrix.

    The damping is the same on every servo, c: with M = V L V^T, the propagator
    expm(-dt c M^-1) = V exp(-dt c / L) V^T (as ServoDrive._step_maps, without M^-1).
    """
    eigenvalues, vectors = np.linalg.eigh(0.5 * (mass + mass.T))
    change = np.expm1(-dt * damping / eigenvalues)
    propagator_change = (vectors * change) @ vectors.T  # Phi - 1
    gain = (vectors * (eigenvalues * change / dt)) @ vectors.T  # M (Phi - 1) / dt
    end_rates = rates + propagator_change @ offset
    rows[:6] = gain @ offset
    voltage = v0 - voltage_per_rate * end_rates
    rows[6:12] = voltage
    rows[12:18] = (voltage - back_emf_per_rate * end_rates) / resistance
