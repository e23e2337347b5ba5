"""Hand-made probes: small plausible bugs, one at a time, each run against its module's tests.

    nice -n 19 python tests/mutation_probes.py            # every probe
    nice -n 19 python tests/mutation_probes.py 3 7        # some, by number

Not part of the default test suite (the name matches neither ``*_test.py`` nor
``test_*.py``). Each probe copies rig/, plugins/ (as ``rig_plugins``) and tests/ into a
temporary folder, replaces one snippet of one file there (the snippet must occur exactly
once), runs that module's test files with ``pytest -x`` from the copy and prints
``caught`` (a test failed) or ``NOT CAUGHT``. The work tree is never changed. These
complement mutmut (benchmarks/mutation_table.py): they are the bugs a reviewer would try
(a transposed map, a factor of two, a band edge, a wrong sign), including in the numba
kernels that mutmut cannot mutate.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

_DEVICES = ("tests/reference_devices_test.py", "tests/gyroscope_gimbal_test.py",
            "tests/device_cases_test.py")

# (file in the copy, test files, original snippet, bug, what the bug is)
PROBES: list[tuple[str, tuple[str, ...], str, str, str]] = [
    ("rig/metrics.py", ("tests/metrics_test.py",),
     "sigma_y = math.sqrt(float(np.mean(dy * dy)))",
     "sigma_y = math.sqrt(float(np.sum(dy * dy)) / (y.size - 1))",
     "Pearson r: sample standard deviation for one signal"),
    ("rig/metrics.py", ("tests/metrics_test.py",),
     "return float((peak - window + offset) / rate_hz)",
     "return float((peak - window - offset) / rate_hz)",
     "lag: sub-sample refinement with the wrong sign"),
    ("rig/metrics.py", ("tests/metrics_test.py",),
     "inside = np.flatnonzero((frequencies >= band[0]) & (frequencies <= band[1]))",
     "inside = np.flatnonzero((frequencies > band[0]) & (frequencies <= band[1]))",
     "dominant frequency: lower band edge excluded"),
    ("rig/metrics.py", ("tests/metrics_test.py",),
     "return float(np.sqrt(np.mean((y - x) ** 2)))",
     "return float(np.sqrt(np.mean((y - x) ** 2) / 2.0))",
     "RMS error: a factor of sqrt(2)"),
    ("rig/suppression.py", ("tests/suppression_test.py",),
     "tremor_band_power_reduction_db=-10.0 * math.log10(ratio)",
     "tremor_band_power_reduction_db=-20.0 * math.log10(ratio)",
     "suppression: power reduction in amplitude dB (20 log10)"),
    ("rig/suppression.py", ("tests/suppression_test.py",),
     "voluntary_after = band_power(frequencies, psd_after, settings.voluntary_band_hz)",
     "voluntary_after = band_power(frequencies, psd_before, settings.voluntary_band_hz)",
     "suppression: voluntary band of the suppressed run read from the unsuppressed one"),
    ("rig/inertia.py", ("tests/inertia_test.py", "tests/dynamics_test.py"),
     "box_inertia(geometry.tool_mass, TOOL_SIZE)",
     "box_inertia(2.0 * geometry.tool_mass, TOOL_SIZE)",
     "inertia: the tool's inertia doubled"),
    ("rig/inertia.py", ("tests/inertia_test.py", "tests/dynamics_test.py"),
     "return np.diag([b * b + c * c, a * a + c * c, a * a + b * b]) * mass / 12.0",
     "return np.diag([a * a + c * c, b * b + c * c, a * a + b * b]) * mass / 12.0",
     "inertia: box moments about x and y swapped"),
    ("rig/inertia.py", ("tests/inertia_test.py", "tests/dynamics_test.py"),
     "transverse = mass * (3.0 * radius**2 + length**2) / 12.0",
     "transverse = mass * (radius**2 + length**2) / 12.0",
     "inertia: cylinder transverse moment with r^2 for 3 r^2"),
    ("rig/dynamics.py", ("tests/dynamics_test.py",),
     "mass[i, i] += shaft_inertias[i] + rod_mass / 3.0 * (tangents[i] @ tangents[i])",
     "mass[i, i] += shaft_inertias[i] + rod_mass / 6.0 * (tangents[i] @ tangents[i])",
     "dynamics (numba kernel): rod end term m/6 for m/3"),
    ("rig/dynamics.py", ("tests/dynamics_test.py",),
     "horns[i] = axis @ horn.tensor @ axis + horn.mass * lever @ lever",
     "horns[i] = axis @ horn.tensor @ axis",
     "dynamics: horn inertia without the parallel-axis term"),
    ("rig/dynamics.py", ("tests/dynamics_test.py",),
     "generalized[i] += horn_inertia(geometry, i).mass * gravity @ tip_maps[i][:, i] / 2.0",
     "generalized[i] += horn_inertia(geometry, i).mass * gravity @ tip_maps[i][:, i]",
     "dynamics: horn weight at the tip instead of its centre"),
    ("rig/kinematics.py", ("tests/kinematics_test.py",),
     "np.stack([cp * ct, -sp, zero], axis=-1),",
     "np.stack([cp * ct, sp, zero], axis=-1),",
     "kinematics: Euler-rate map with a sign flip"),
    ("rig/kinematics.py", ("tests/kinematics_test.py",),
     "np.stack([cp * ct, cp * st * sf - sp * cf, cp * st * cf + sp * sf], axis=-1),",
     "np.stack([cp * ct, cp * st * sf + sp * cf, cp * st * cf + sp * sf], axis=-1),",
     "kinematics: one rotation-matrix entry with the wrong sign"),
    ("rig/geometry.py", ("tests/geometry_test.py",),
     "return _PAIR_CENTRES_RAD + _PAIR_SIDES * gap_angle / 2.0",
     "return _PAIR_CENTRES_RAD + _PAIR_SIDES * gap_angle",
     "geometry: anchors spread by the whole gap, not half"),
    ("rig/transforms.py", ("tests/transforms_test.py",),
     "source_times = np.clip(motion.t - delay_s, motion.t[0], motion.t[-1])",
     "source_times = np.clip(motion.t + delay_s, motion.t[0], motion.t[-1])",
     "transforms: shift advances instead of delaying"),
    ("rig/transforms.py", ("tests/transforms_test.py",),
     'sos = sps.butter(8, 0.4 * rate_hz, btype="lowpass", fs=motion.rate_hz, output="sos")',
     'sos = sps.butter(8, 0.6 * rate_hz, btype="lowpass", fs=motion.rate_hz, output="sos")',
     "transforms: resample's anti-alias cut-off above the new Nyquist frequency"),
    ("rig/transforms.py", ("tests/transforms_test.py",),
     "carrier = np.exp(2j * np.pi * shift_hz * (motion.t - motion.t[0]))",
     "carrier = np.exp(-2j * np.pi * shift_hz * (motion.t - motion.t[0]))",
     "transforms: frequency shift the wrong way"),
    ("rig/imu_model.py", ("tests/imu_model_test.py",),
     "point_acc = np.cross(alpha, offset) + np.cross(omega, np.cross(omega, offset))",
     "point_acc = np.cross(alpha, offset) - np.cross(omega, np.cross(omega, offset))",
     "imu model: centripetal acceleration with the wrong sign"),
    ("rig/imu_model.py", ("tests/imu_model_test.py",),
     "dtheta * cf + dpsi * sf * ct,",
     "dtheta * cf + dpsi * cf * ct,",
     "imu model: body rate with cos for sin"),
    ("rig/signals.py", ("tests/signals_test.py",),
     "wave = wave + ratio * np.sin(order * axis_phase + offset)",
     "wave = wave + ratio * np.sin(order * phase + offset)",
     "signals: harmonics ignore the axis's phase offset"),
    ("rig_plugins/viscous_damper.py", ("tests/reference_devices_test.py",),
     "axis_torque = np.minimum(np.maximum(-self.damping * state.wrist_rates,",
     "axis_torque = np.minimum(np.maximum(-self.damping * state.wrist_angles,",
     "viscous damper: a spring on the angle instead of a damper on the rate"),
    ("rig_plugins/tuned_absorber.py", ("tests/reference_devices_test.py",),
     "self.damping = 2.0 * damping_ratio * mass * omega",
     "self.damping = damping_ratio * mass * omega",
     "tuned absorber: damping c = zeta m omega (half)"),
    ("rig_plugins/gyroscope.py", ("tests/reference_devices_test.py",),
     "torque = -_cross(omega, momentum)",
     "torque = _cross(omega, momentum)",
     "gyroscope: reaction torque with the wrong sign"),
    ("rig/emulate.py", ("tests/emulate_offline_test.py",),
     "generalized[a] += (rate_map[0, a] * moment[0] + rate_map[1, a] * moment[1]",
     "generalized[a] += (rate_map[a, 0] * moment[0] + rate_map[a, 1] * moment[1]",
     "emulate (issue 17's module, behaviour test only): E where E^T belongs (two terms)"),
    # second session: the modules of issues 13, 15 and 17, tests only
    ("rig/fusion.py", ("tests/fusion_test.py", "tests/fusion_roundtrip_test.py"),
     "kf.F = np.array([[1.0, -dt], [0.0, 1.0]])",
     "kf.F = np.array([[1.0, dt], [0.0, 1.0]])",
     "fusion: the Kalman transition with +dt where -dt belongs (the issue's example)"),
    ("rig/fusion.py", ("tests/fusion_test.py", "tests/fusion_roundtrip_test.py"),
     "unlevel = axes @ level.rotation @ axes.T",
     "unlevel = axes @ level.rotation.T @ axes.T",
     "fusion: the levelling undone with the rotation's transpose"),
    ("rig/fusion.py", ("tests/fusion_test.py", "tests/fusion_roundtrip_test.py"),
     "lever = level.rotation.T @ lever_leveled",
     "lever = level.rotation @ lever_leveled",
     "fusion: the lever arm turned back the wrong way"),
    ("rig/kalman_smoother.py", ("tests/kalman_smoother_test.py", "tests/fusion_test.py"),
     "p00 = a00 * i00 + kr0 * k0",
     "p00 = a00 * i00",
     "Kalman update: the Joseph form's K R K^T left out of the angle's variance"),
    ("rig/kalman_smoother.py", ("tests/kalman_smoother_test.py", "tests/fusion_test.py"),
     "xp0 = (f[0, 0] * xk0 + f[0, 1] * xk1) + b[0] * u[k + 1]",
     "xp0 = (f[0, 0] * xk0 + f[0, 1] * xk1) + b[0] * u[k]",
     "RTS smoother: the prior mean made with the step's own input, not the next step's"),
    ("rig/kalman_smoother.py", ("tests/kalman_smoother_test.py", "tests/fusion_test.py"),
     "gains = np.empty((max(1, min(settled, n - 1)), 2, 2))",
     "gains = np.empty((max(1, min(settled // 2, n - 1)), 2, 2))",
     "RTS smoother: one gain standing for the rest before the covariance has settled"),
    ("rig/digital_control.py", ("tests/pid_reference_test.py",
                                "tests/digital_drive_reference_test.py"),
     "self._gamma = gains.kd / (tf + period)",
     "self._gamma = 1.1 * gains.kd / (tf + period)",
     "digital PID: derivative gain 10 % high (the issue's example)"),
    ("rig/digital_control.py", ("tests/pid_reference_test.py",
                                "tests/digital_drive_reference_test.py"),
     "if not ((last >= supply and error > 0.0) or (last <= -supply and error < 0.0)):",
     "if True:",
     "digital PID: no anti-windup"),
    ("rig/actuators.py", ("tests/pid_reference_test.py",),
     "winding_up = np.sign(self._modes) * error > 0.0",
     "winding_up = np.sign(self._modes) * error > 1e9",
     "continuous drive: no anti-windup"),
    ("rig/actuators.py", ("tests/actuators_test.py", "tests/pid_reference_test.py"),
     "self._gamma = gains.kd / (tf + dt)",
     "self._gamma = 1.1 * gains.kd / (tf + dt)",
     "continuous drive: derivative gain 10 % high"),
    ("rig/control.py", ("tests/control_test.py", "tests/pid_reference_test.py",
                        "tests/control_reference_test.py"),
     "beta, gamma = tf / (tf + period), gains.kd / (tf + period)",
     "beta, gamma = tf / (tf + period), gains.kd / tf",
     "control: the sampled PID's derivative without the period in its gain"),
    ("rig/workspace.py", ("tests/workspace_test.py", "tests/workspace_reference_test.py"),
     "displacement = poses[:, :3] + height * R[:, :, 2]",
     "displacement = poses[:, :3] + height * R[:, 2, :]",
     "workspace: the tool axis read from R's transpose"),
    ("rig_plugins/gyroscope.py", ("tests/gyroscope_gimbal_test.py",),
     "self.transverse_inertia = 0.5 * spin_inertia",
     "self.transverse_inertia = spin_inertia",
     "gyroscope: the gimbal's transverse inertia J instead of a thin disc's J / 2"),
    # third session: the devices, imu, emulate and the ideal drive's load
    ("rig_plugins/tuned_absorber.py", _DEVICES,
     "ux, uy, uz = vx + wy * az - wz * ay, vy + wz * ax - wx * az, vz + wx * ay - wy * ax",
     "ux, uy, uz = vx, vy, vz",
     "tuned absorber: the mount's velocity without omega x r"),
    ("rig_plugins/tuned_absorber.py", _DEVICES,
     "(fx - m * gx, fy - m * gy, fz - m * gz)", "(fx, fy, fz)",
     "tuned absorber: the mass's weight not balanced"),
    ("rig_plugins/active_wflc.py", _DEVICES,
     "1.0 - math.exp(-2.0 * math.pi * self.bandwidth * dt)",
     "1.0 - math.exp(-self.bandwidth * dt)",
     "active orthosis: the actuator's bandwidth in Hz used as rad/s"),
    ("rig_plugins/gyroscope.py", _DEVICES,
     "torque = -_cross(omega + rate * g, momentum) - j * acceleration * g",
     "torque = -_cross(omega + rate * g, momentum)",
     "gyroscope: the gimbal's reaction without the wheel's transverse inertia"),
    ("rig/imu.py", ("tests/imu_test.py", "tests/imu_loader_cases_test.py"),
     "inside = np.flatnonzero((elapsed >= start) & (elapsed < stop))",
     "inside = np.flatnonzero((elapsed >= start) & (elapsed <= stop))",
     "imu: a window's end included"),
    ("rig/emulate.py", ("tests/emulate_offline_test.py",),
     "tremor_torque -= _hand_gravity_along(reference, hand, world.gravity)",
     "tremor_torque += _hand_gravity_along(reference, hand, world.gravity)",
     "emulate: the hand's weight compensated with the wrong sign"),
    ("rig/actuators.py", ("tests/drive_cases_test.py",),
     "            torque = total - load\n",
     "            torque = total\n",
     "ideal drive: the known horn load counted in the servos' torque"),
    # fourth session: the servo loop's gravity feed-forward (the regression of d434282)
    ("rig/simulation.py", ("tests/physics_test.py", "tests/replay_loop_reference_test.py"),
     "            if wants_feedforward:  # gravity's share, refreshed with the inertia\n"
     "                static = dynamics.static_servo_torques(\n"
     "                    geometry, state.platform_pose, gravity, state.servo_angles,"
     " world.payload\n"
     "                )\n"
     "            if j_inverse is not None:\n"
     "                j_inverse = _jacobian_inverse(geometry, state)\n"
     "        if j_inverse is not None or world.tool_loaded:\n"
     "            # what is pushed on the tool this step enters the drive's implicit step as a\n"
     "            # load on the horns, J^-T [F; M] (the virtual work of the wrench)\n"
     "            if j_inverse is None:\n"
     "                drive.carry_load()\n"
     "                j_inverse = _jacobian_inverse(geometry, state)\n"
     "            drive.horn_load = j_inverse.T @ world.tool_load\n",
     "            if j_inverse is not None:\n"
     "                j_inverse = _jacobian_inverse(geometry, state)\n"
     "        if j_inverse is not None or world.tool_loaded:\n"
     "            # what is pushed on the tool this step enters the drive's implicit step as a\n"
     "            # load on the horns, J^-T [F; M] (the virtual work of the wrench)\n"
     "            if j_inverse is None:\n"
     "                drive.carry_load()\n"
     "                j_inverse = _jacobian_inverse(geometry, state)\n"
     "            drive.horn_load = j_inverse.T @ world.tool_load\n"
     "            if wants_feedforward:\n"
     "                static = dynamics.static_servo_torques(\n"
     "                    geometry, state.platform_pose, gravity, state.servo_angles,"
     " world.payload\n"
     "                )\n",
     "servo loop: gravity's static torque in the feed-forward only while a load is pushed"
     " on the tool (d434282's regression)"),
]


def _copy(folder: Path) -> None:
    ignore = shutil.ignore_patterns("__pycache__", "*.nbi", "*.nbc", ".hypothesis")
    for name, target in (("rig", "rig"), ("plugins", "rig_plugins"), ("tests", "tests")):
        shutil.copytree(ROOT / name, folder / target, ignore=ignore)
    (folder / "pyproject.toml").write_text(
        '[tool.pytest.ini_options]\npython_files = ["*_test.py", "test_*.py"]\n')


def run_probe(index: int) -> bool:
    """Apply probe ``index``, run its tests; True when a test fails (the bug is caught)."""
    path, tests, original, bug, _ = PROBES[index]
    with tempfile.TemporaryDirectory(prefix="tremor-rig-probe-") as scratch:
        folder = Path(scratch)
        _copy(folder)
        target = folder / path
        text = target.read_text()
        if text.count(original) != 1:
            raise SystemExit(f"probe {index}: the snippet occurs {text.count(original)} times "
                             f"in {path}, expected once: {original!r}")
        target.write_text(text.replace(original, bug))
        environment = {**os.environ, "PYTHONPATH": str(folder),
                       "TREMOR_RIG_HYPOTHESIS_PROFILE": "mutation"}
        command = [sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider",
                   *tests]
        result = subprocess.run(command, cwd=folder, env=environment, capture_output=True)
        return result.returncode != 0


def main(arguments: list[str]) -> int:
    chosen = [int(a) for a in arguments] if arguments else range(len(PROBES))
    missed = 0
    for index in chosen:
        path, _, _, _, what = PROBES[index]
        caught = run_probe(index)
        missed += not caught
        print(f"{index:2d} {'caught    ' if caught else 'NOT CAUGHT'} {path}: {what}",
              flush=True)
    print(f"{len(chosen) - missed} of {len(chosen)} probes caught")
    return 1 if missed else 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
