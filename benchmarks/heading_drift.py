"""How far a long recording's fused heading wanders from a perfect gyroscope.

    python benchmarks/heading_drift.py [--durations 30 300 900 3600]

The long-run benchmark's recording (``long_run_memory.py --case recording``,
benchmarks/tremor_recording.py): 5 Hz synthetic tremor of 2, 4 and 3 deg (abad, exfl,
supr) read by a simulated IMU with a gyroscope at 200 Hz, no bias, no noise, written once
in our csv format, as long as the longest duration and 10 s more (the tremor's slow
amplitude and frequency drifts are drawn over that length, so the figures of a duration
depend on the longest one asked for). For each duration a scenario reading that file is
built as a run builds its input (rig.scenario_objects.build_input: the default
quaternion orientation path), with the whole motion and with ``motion: tremor``; printed
per axis is the largest angle from neutral, beside the true motion's over the same
samples. The axis about gravity (abad here) is the heading, which the accelerometer does
not observe.
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np
from tremor_recording import tremor_motion, write_tremor_recording

from rig.scenario import parse_scenario
from rig.scenario_objects import build_input
from rig.signals import AXES


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--durations", type=float, nargs="+", default=[30, 300, 900, 3600])
    options = parser.parse_args()
    longest = max(options.durations) + 10.0
    truth = tremor_motion(longest)
    with tempfile.TemporaryDirectory() as folder:
        path = write_tremor_recording(Path(folder) / "imu.csv", longest, truth)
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
