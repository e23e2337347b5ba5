"""The rig's compliance to a sinusoidal torque at the tool against physics_hz (issue 14).

Prints |compliance| (rad/N m) and its phase at 5 and 20 Hz, in replay (servos holding
home) and emulate (the virtual wrist), for each physics rate, and its error against the
finest rate; the "explicit" column is the replay drive left without the load in its
step (the load seen one step late, as before issue 14).

    python benchmarks/load_compliance.py [--rates 1000 2000 5000 10000]
"""

from __future__ import annotations

import argparse
import math

import numpy as np

from rig.actuators import DCMotorDrive
from rig.compliance import tool_compliance


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rates", type=float, nargs="+", default=[1000, 2000, 5000, 10000])
    arguments = parser.parse_args()
    rates = sorted(arguments.rates)
    print("| mode | f (Hz) | physics_hz | compliance (rad/N m) | phase (deg) | error vs "
          f"{rates[-1]:g} Hz | explicit load, error |")
    print("|---|---|---|---|---|---|---|")
    for mode in ("replay", "emulate"):
        for frequency in (5.0, 20.0):
            values = {rate: tool_compliance(frequency, rate, mode) for rate in rates}
            reference = abs(values[rates[-1]])
            for rate in rates:
                value = values[rate]
                explicit = "-"
                if mode == "replay":
                    drive = DCMotorDrive(1.0 / rate)
                    drive.carry_load = lambda: None  # the load stays out of the drive's step
                    late = abs(tool_compliance(frequency, rate, mode, drive=drive))
                    explicit = f"{late:.4e}, {100 * (late / reference - 1):+.1f} %"
                print(f"| {mode} | {frequency:g} | {rate:g} | {abs(value):.4e} | "
                      f"{math.degrees(np.angle(value)):.1f} | "
                      f"{100 * (abs(value) / reference - 1):+.2f} % | {explicit} |", flush=True)


if __name__ == "__main__":
    main()
