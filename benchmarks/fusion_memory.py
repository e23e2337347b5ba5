"""Peak memory and CPU time of the IMU fusion against the recording's duration.

    nice -n 5 python benchmarks/fusion_memory.py [--hours 0.1 0.5 1] [--rate-hz 100]
        [--baseline SOURCE_TREE] [--baseline-hours 0.1 0.5 1] [--source SOURCE_TREE]
        [--path kalman|orientation]

Each duration is a synthetic recording with a gyroscope (a 5 Hz, 0.05 rad tilt about one
axis, white noise on both sensors, seeded) fused by ``rig.fusion.fuse_with_report`` with
the default settings for it (``KalmanSettings.tuned()``: RTS smoothing, the lever arm,
six refinement passes at most): the path of a recording without a gyroscope, or with
``input.recording.kalman`` set. ``--path orientation`` measures instead the default path of
a recording with a gyroscope, ``rig.orientation.orientation_wrist_motion`` (x-io's Fusion
AHRS, the robust average orientation as neutral). Each runs in a fresh process, which
first fuses a 60 s recording (imports, numba's cache) and makes the recording, then
prints the resident
memory before the fusion (``VmRSS``), its peak during it (``VmHWM``, reset through
``/proc/self/clear_refs`` just before, so numba's compilation or the warm-up do not hide
it) and the fusion's CPU time.
"per sample" is the peak over the start divided by the samples; the slope between two
durations (peak against samples) leaves out what does not grow. ``--baseline`` runs the
same with another source tree (a folder holding ``rig/``, e.g. ``git archive main rig |
tar -x -C DIR``) side by side, and compares the fused angles of the two trees (largest
difference over the largest angle); ``--source`` makes the "this" rows import another
tree too. The machine's time for 10^7 additions in Python is printed first: absolute
times on a loaded machine say little, the ratios of one run do.
"""

from __future__ import annotations

import argparse
import itertools
import json
import os
import subprocess
import sys
import tempfile
import time

from source_tree import PREAMBLE

_CHILD = PREAMBLE + r"""
import json, time
import numpy as np
import rig
from rig.fusion import fuse_with_report
from rig.imu import ImuRecording
from rig.orientation import orientation_wrist_motion

def recording(n, hz):
    t = np.arange(n) / hz
    rng = np.random.default_rng(0)
    tilt = 0.05 * np.sin(2 * np.pi * 5 * t)
    acc = np.column_stack([9.81 * np.sin(tilt), np.zeros(n), 9.81 * np.cos(tilt)])
    acc += 0.05 * rng.standard_normal((n, 3))
    gyro = np.column_stack([np.zeros(n), 0.05 * 2 * np.pi * 5 * np.cos(2 * np.pi * 5 * t),
                            np.zeros(n)])
    gyro += 0.01 * rng.standard_normal((n, 3))
    return ImuRecording(t=t, acc=acc, gyro=gyro, rate_hz=hz, source="<synthetic>",
                        format="csv")

def status_bytes(field):
    with open("/proc/self/status") as status:
        for line in status:
            if line.startswith(field + ":"):
                return int(line.split()[1]) * 1024

hours, hz, out = float(sys.argv[1]), float(sys.argv[2]), sys.argv[3]
fuse = orientation_wrist_motion if sys.argv[4] == "orientation" else fuse_with_report
fuse(recording(int(60 * hz), hz))
record = recording(int(round(hours * 3600 * hz)), hz)
with open("/proc/self/clear_refs", "w") as clear:  # the peak from here on (Linux >= 4.0)
    clear.write("5")
start = status_bytes("VmRSS")
cpu = time.process_time()
motion, report = fuse(record)
cpu = time.process_time() - cpu
peak = status_bytes("VmHWM")
np.save(out, motion.as_array())
print(json.dumps({"rig": os.path.dirname(rig.__file__), "samples": record.t.size,
                  "start_b": start, "peak_b": peak, "cpu_s": cpu}))
"""


def _additions_s() -> float:
    """CPU time of 10^7 additions in a Python loop, the machine's speed figure."""
    start, total = time.process_time(), 0
    for i in range(10**7):
        total += i
    return time.process_time() - start


def _measure(hours: float, rate_hz: float, source: str | None, out: str, path: str
             ) -> dict:
    env = dict(os.environ)
    if source:
        env["TREMOR_RIG_SOURCE"] = os.path.abspath(source)
    process = subprocess.run(
        [sys.executable, "-c", _CHILD, str(hours), str(rate_hz), out, path],
        capture_output=True, text=True, env=env, check=False,
    )
    if process.returncode != 0:
        raise RuntimeError(process.stderr)
    return json.loads(process.stdout.strip().splitlines()[-1])


def _row(label: str, hours: float, result: dict) -> str:
    n = result["samples"]
    grown = result["peak_b"] - result["start_b"]
    return (f"{label:9s} {hours:6.2f} h {n:10d} {result['start_b'] / 1e6:9.1f} MB "
            f"{result['peak_b'] / 1e6:9.1f} MB {grown / n:8.0f} B {result['cpu_s']:9.1f} s")


def _slopes(label: str, rows: list[tuple[float, dict]]) -> None:
    for (h0, a), (h1, b) in itertools.pairwise(rows):
        slope = (b["peak_b"] - a["peak_b"]) / (b["samples"] - a["samples"])
        cpu = (b["cpu_s"] - a["cpu_s"]) / (b["samples"] - a["samples"]) * 1e6
        print(f"{label:9s} {h0:g} -> {h1:g} h: peak {slope:6.0f} B a sample, "
              f"CPU {cpu:7.1f} s per million samples")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--hours", type=float, nargs="+", default=[0.1, 0.5, 1.0])
    parser.add_argument("--rate-hz", type=float, default=100.0)
    parser.add_argument("--baseline", help="another source tree, run side by side")
    parser.add_argument("--baseline-hours", type=float, nargs="+")
    parser.add_argument("--source", help="the source tree of the rows marked 'this'")
    parser.add_argument("--path", choices=("kalman", "orientation"), default="kalman",
                        help="the per-axis Kalman fusion, or the orientation filter")
    args = parser.parse_args(argv)
    print(f"10^7 additions in Python: {_additions_s():.2f} s CPU; path: {args.path}",
          flush=True)
    print(f"{'tree':9s} {'duration':>8s} {'samples':>10s} {'start':>12s} {'peak':>12s} "
          f"{'per sample':>10s} {'CPU':>11s}", flush=True)
    trees = [("this", args.source, args.hours)]
    if args.baseline:
        trees.append(("baseline", args.baseline, args.baseline_hours or args.hours))
    results: dict[str, list[tuple[float, dict]]] = {label: [] for label, _, _ in trees}
    with tempfile.TemporaryDirectory() as folder:
        for hours in sorted({h for _, _, hs in trees for h in hs}):
            for label, source, hs in trees:
                if hours not in hs:
                    continue
                out = os.path.join(folder, f"{label}-{hours}.npy")
                result = _measure(hours, args.rate_hz, source, out, args.path)
                results[label].append((hours, result))
                print(_row(label, hours, result), flush=True)
            if args.baseline and all(hours in hs for _, _, hs in trees):
                import numpy as np

                this = np.load(os.path.join(folder, f"this-{hours}.npy"))
                base = np.load(os.path.join(folder, f"baseline-{hours}.npy"))
                difference = np.max(np.abs(this - base)) / np.max(np.abs(base))
                print(f"{'':9s} {hours:6.2f} h angles: largest difference {difference:.1e} "
                      "of the largest angle", flush=True)
    for label, rows in results.items():
        _slopes(label, rows)
        if rows:
            print(f"{label:9s} rig from {rows[0][1]['rig']}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
