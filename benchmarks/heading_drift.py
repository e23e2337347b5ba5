"""How far a long recording's fused heading wanders from a perfect gyroscope.

    python benchmarks/heading_drift.py [--durations 30 300 900 3600]

The long-run benchmark's recording (``long_run_memory.py --case recording``): 5 Hz
synthetic tremor of 2, 4 and 3 deg (abad, exfl, supr) read by a simulated IMU with a
gyroscope at 200 Hz (rig.imu_model.simulate_imu, no bias, no noise), written once in our
csv format. For each duration a scenario reading that file is built as a run builds its
input (rig.scenario_objects.build_input: the default quaternion orientation path), with
the whole motion and with ``motion: tremor``; printed per axis is the largest angle from
neutral, beside the true motion's over the same samples. The axis about gravity (abad
here) is the heading, which the accelerometer does not observe.
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np

from rig.imu import write_csv
from rig.imu_model import simulate_imu
from rig.scenario import parse_scenario
from rig.scenario_objects import build_input
from rig.signals import AXES, TremorSettings, synthetic_tremor


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--durations", type=float, nargs="+", default=[30, 300, 900, 3600])
    options = parser.parse_args()
    longest = max(options.durations) + 10.0
    truth = synthetic_tremor(TremorSettings(duration_s=longest, rate_hz=200.0,
                                            frequency_hz=5.0, amplitude_deg=(2.0, 4.0, 3.0)),
                             seed=1)
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "imu.csv"
        write_csv(simulate_imu(truth, seed=1), path)
        print("largest angle from neutral, deg: " + ", ".join(AXES) + "  (true motion)")
        for duration in options.durations:
            for motion in ("full", "tremor"):
                document = {"name": "drift", "seed": 1, "duration_s": duration,
                            "input": {"recording": {"path": str(path), "format": "csv",
                                                    "motion": motion}}}
                fused = build_input(parse_scenario(document, "drift"), Path(folder))
                found = [np.degrees(np.abs(getattr(fused, name)).max()) for name in AXES]
                true = [np.degrees(np.abs(getattr(truth, name)[:fused.t.size]).max())
                        for name in AXES]
                print(f"  {duration:6g} s, motion {motion:<6}: "
                      + ", ".join(f"{value:5.1f}" for value in found)
                      + "  (" + ", ".join(f"{value:4.1f}" for value in true) + ")",
                      flush=True)


if __name__ == "__main__":
    main()
