"""Suppression of each bundled device under both emulate couplings (issue 14).

For every bundled device scenario, runs it with ``emulate.coupling: ideal`` (the device's
wrench straight into the virtual wrist) and ``sensor`` (the admittance controller on the
simulated force/torque sensor, the default), and prints the tremor-band power reduction
per axis (dB, positive = less tremor), the sensor compensation's RMS error and the
devices' RMS torque (N m, EX/FL), and the run's real-time factor.

    python benchmarks/coupling_suppression.py [--duration-s 8]
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

from rig.bundled import SCENARIOS_DIR
from rig.run import run_scenario
from rig.scenario import load_scenario, parse_scenario

DEVICES = ("device_viscous_damper", "device_tuned_absorber", "device_gyroscope",
           "device_active_wflc")


def suppression(name: str, coupling: str, duration_s: float) -> dict:
    scenario, folder = load_scenario(Path(SCENARIOS_DIR) / f"{name}.yaml")
    document = scenario.model_dump(mode="json")
    document["emulate"]["coupling"] = coupling
    document["duration_s"] = duration_s
    document["input"]["synthetic"]["duration_s"] = duration_s + 1.0
    document["outputs"].update({"figures": False, "rerun": "off"})
    scenario = parse_scenario(document, "benchmark")
    with tempfile.TemporaryDirectory() as scratch:
        start = time.process_time()
        summary = run_scenario(scenario, folder, Path(scratch) / "out")
        cpu = time.process_time() - start
        metrics = json.loads((Path(scratch) / "out" / "metrics.json").read_text())
    emulate = metrics["runs"]["suppressed"].get("emulate", {})
    return {"db": {axis: (None if figures is None else figures["tremor_band_power_reduction_db"])
                   for axis, figures in summary["suppression"].items()},
            "error": emulate.get("sensor_model_error_nm", {}).get("exfl"),
            "torque": emulate.get("device_torque_rms_nm", {}).get("exfl"),
            "realtime": 2 * duration_s / cpu}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration-s", type=float, default=8.0)
    arguments = parser.parse_args()
    print("| device | coupling | abad dB | exfl dB | supr dB | sensor error exfl (N m) | "
          "device torque exfl RMS (N m) | x real time (CPU) |")
    print("|---|---|---|---|---|---|---|---|")
    for name in DEVICES:
        for coupling in ("ideal", "sensor"):
            row = suppression(name, coupling, arguments.duration_s)

            def number(value, form=".2f"):
                return "-" if value is None else format(value, form)

            print(f"| {name.removeprefix('device_')} | {coupling} | "
                  + " | ".join(number(row["db"][axis]) for axis in ("abad", "exfl", "supr"))
                  + f" | {number(row['error'], '.2e')} | {number(row['torque'], '.2e')} | "
                  f"{row['realtime']:.1f} |", flush=True)


if __name__ == "__main__":
    main()
