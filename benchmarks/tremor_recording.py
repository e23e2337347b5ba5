"""The recording the long-run benchmarks replay: 5 Hz synthetic tremor read by an IMU.

5 Hz synthetic tremor of 2, 4 and 3 deg (abad, exfl, supr; rig.signals.synthetic_tremor,
seed 1) read by a simulated IMU with a gyroscope at 200 Hz (rig.imu_model.simulate_imu:
6 cm from the wrist pivot, no bias, no noise), written in our csv format.
"""

from __future__ import annotations

from pathlib import Path

from rig.imu import write_csv
from rig.imu_model import simulate_imu
from rig.signals import TremorSettings, WristMotion, synthetic_tremor


def tremor_motion(duration_s: float) -> WristMotion:
    """The true wrist motion of the recording, rad."""
    return synthetic_tremor(TremorSettings(duration_s=duration_s, rate_hz=200.0,
                                           frequency_hz=5.0, amplitude_deg=(2.0, 4.0, 3.0)),
                            seed=1)


def write_tremor_recording(path: str | Path, duration_s: float,
                           motion: WristMotion | None = None) -> Path:
    """Write ``duration_s`` of the recording to ``path`` (``motion``: its true motion, if
    already made)."""
    return write_csv(simulate_imu(motion or tremor_motion(duration_s), seed=1), path)
