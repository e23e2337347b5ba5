"""Loading a big recording: time and peak memory of the window a run uses.

Generates a 3-million-row recording in our csv format (100 Hz, 8.3 h, accelerometer and
gyroscope), then measures, each in a fresh interpreter (peak RSS from getrusage):

- the window a 3 s run uses (``window_s: [0, 8]``: duration + 5 s margin), read,
  checked and fused into wrist angles, as `tremor-rig run` does it;
- the whole file through the columnar reader (no window), read and checked only;
- the row-by-row reader the loader falls back on (to name a bad row), on the first
  300,000 rows, scaled by 10.

    python benchmarks/recording_loader.py [--rows 3000000] [--file /tmp/big.csv]

``--windows``: a 60 s window at the start and at the end of a 5 min, a 1 h and a 24 h
recording (the same generator, written in pieces to a temporary folder), read and
checked, each in a fresh interpreter, side by side; ``--against TREE`` measures another
source tree (e.g. main's) the same way in the same run; times are CPU time. ``--run-s S``
adds a whole ``tremor-rig run`` of S s replaying the last 60 s of each file (peak
resident memory of the run's process).

    python benchmarks/recording_loader.py --windows [--against OLD_TREE] [--run-s 10]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

MEASURE = r"""
import json, resource, sys, time
from pathlib import Path
start = time.perf_counter()
path, what = Path(sys.argv[1]), sys.argv[2]
if what == "baseline":
    import rig.recording_input  # noqa: F401
elif what == "window":
    from rig.recording_input import recording_motion
    from rig.scenario import RecordingSpec
    motion, report = recording_motion(RecordingSpec(path=path, format="csv"), path.parent,
                                      "bench", duration_s=3.0)
    assert motion.n_samples == 800, motion.n_samples
elif what.startswith("window:"):
    import pyarrow.csv, scipy.ndimage  # noqa: F401  (imported before the peak is reset)
    from rig.imu import load_recording_with_report
    from rig.recording_quality import RecordingPolicy
    def status(key):
        for line in open("/proc/self/status"):
            if line.startswith(key):
                return int(line.split()[1]) / 1024
    before = status("VmRSS:")
    with open("/proc/self/clear_refs", "w") as stream:
        stream.write("5")  # resets VmHWM to the current resident size
    begin = float(what.split(":")[1])
    cpu = time.process_time()
    recording, _ = load_recording_with_report(path, "csv",
                                              RecordingPolicy(window_s=(begin, begin + 60.0)))
    cpu = time.process_time() - cpu
    assert 5990 <= recording.n_samples <= 6000, recording.n_samples
    print(json.dumps({"load_cpu_s": cpu, "over_mb": status("VmHWM:") - before,
                      "peak_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))
    sys.exit(0)
elif what == "whole":
    from rig.imu import load_recording_with_report
    recording, _ = load_recording_with_report(path, "csv")
elif what == "rows":
    import itertools
    from rig.imu import _numeric_columns
    with path.open() as stream:
        lines = [line.split(",") for line in itertools.islice(stream, 1, 300_001)]
    _numeric_columns(str(path), lines, ["c"] * 7, 2)
elapsed = time.perf_counter() - start
cpu_s = time.process_time()
peak_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
print(json.dumps({"s": elapsed, "cpu_s": cpu_s, "peak_mb": peak_mb}))
"""


def generate(path: Path, rows: int, piece: int = 1_000_000) -> None:
    """``rows`` rows at 100 Hz, written ``piece`` rows at a time (the same bytes)."""
    import pyarrow as pa
    from pyarrow import csv as arrow_csv

    with arrow_csv.CSVWriter(str(path), _columns(0, 1).schema,
                             write_options=arrow_csv.WriteOptions(quoting_style="none")) as writer:
        for first in range(0, rows, piece):
            writer.write_table(pa.table(_columns(first, min(rows, first + piece))))


def _columns(first: int, stop: int):
    import pyarrow as pa

    rate = 100.0
    t = np.arange(first, stop) / rate
    phase = 2 * np.pi * 5.0 * t
    tilt = np.radians(2.0) * np.sin(phase)
    columns = {
        "t_s": t,
        "acc_x_mps2": 9.80665 * np.sin(tilt),
        "acc_y_mps2": 0.05 * np.cos(phase),
        "acc_z_mps2": 9.80665 * np.cos(tilt),
        "gyr_x_radps": 0.01 * np.sin(phase),
        "gyr_y_radps": np.radians(2.0) * 2 * np.pi * 5.0 * np.cos(phase),
        "gyr_z_radps": 0.01 * np.cos(phase),
    }
    return pa.table(columns)


def measure(path: Path, what: str, tree: Path | None = None) -> dict:
    env = None if tree is None else {**os.environ, "PYTHONPATH": str(tree)}
    output = subprocess.run([sys.executable, "-c", MEASURE, str(path), what], check=True,
                            capture_output=True, text=True, env=env,
                            cwd=tree or Path(__file__).resolve().parents[1]).stdout
    return json.loads(output.strip().splitlines()[-1])


RUN = r"""
import resource, subprocess, sys
subprocess.run([sys.executable, "-m", "rig.cli", "run", sys.argv[1], "--out", sys.argv[2],
                "--rerun", "off", "--no-progress"], check=True, stdout=subprocess.DEVNULL)
print(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024)
"""

SCENARIO = """name: window-of-a-long-recording
seed: 0
mode: replay
duration_s: {duration}
input:
  recording: {{path: {path}, format: csv, window_s: [{start}, {stop}]}}
"""


def run_peak(path: Path, start: float, duration_s: float, tree: Path, folder: Path) -> float:
    """Peak resident MB of `tremor-rig run` replaying [start, start + 60] s of ``path``."""
    scenario = folder / f"{path.stem}-{start:g}-{tree.name}.yaml"
    scenario.write_text(SCENARIO.format(duration=duration_s, path=path, start=start,
                                        stop=start + 60.0))
    out = folder / f"out-{scenario.stem}"
    output = subprocess.run([sys.executable, "-c", RUN, str(scenario), str(out)], check=True,
                            capture_output=True, text=True, cwd=tree,
                            env={**os.environ, "PYTHONPATH": str(tree)}).stdout
    return float(output.strip().splitlines()[-1])


def windows(against: Path | None, run_s: float | None = None) -> None:
    """A 60 s window at the start and at the end of 5 min, 1 h and 24 h files; with
    ``run_s``, also the peak of a whole `tremor-rig run` of run_s s replaying the window at
    the end."""
    here = Path(__file__).resolve().parents[1]
    trees = [("this tree", here)] + ([("against", against)] if against else [])
    with tempfile.TemporaryDirectory() as folder:
        files = {}
        for label, seconds in (("5 min", 300), ("1 h", 3600), ("24 h", 86_400)):
            files[label] = (Path(folder) / f"{seconds}s.csv", seconds)
            started = time.process_time()
            generate(files[label][0], seconds * 100)
            print(f"generated {label}: {files[label][0].stat().st_size / 1e6:.0f} MB in "
                  f"{time.process_time() - started:.1f} s CPU")
        print("load CPU s: the load alone; over MB: its peak resident memory over the "
              "resident memory before it (imports done); peak MB: the process's")
        print(f"{'tree':10s} {'file':6s} {'window':>14s} {'load CPU s':>10s} "
              f"{'over MB':>8s} {'peak MB':>8s}")
        for name, tree in trees:
            for label, (path, seconds) in files.items():
                for start in (0.0, seconds - 60.0):
                    result = measure(path, f"window:{start}", tree)
                    print(f"{name:10s} {label:6s} {f'{start:g}-{start + 60:g} s':>14s} "
                          f"{result['load_cpu_s']:10.2f} {result['over_mb']:8.0f} "
                          f"{result['peak_mb']:8.0f}")
        if run_s is None:
            return
        print(f"tremor-rig run, {run_s:g} s replayed from the last 60 s of each file "
              "(--rerun off), peak resident MB of the run's process:")
        for name, tree in trees:
            peaks = [run_peak(path, seconds - 60.0, run_s, tree, Path(folder))
                     for path, seconds in files.values()]
            print(f"{name:10s} " + "  ".join(f"{label}: {peak:5.0f}" for label, peak
                                             in zip(files, peaks, strict=True)))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rows", type=int, default=3_000_000)
    parser.add_argument("--file", type=Path, default=Path("/tmp/tremor_rig_big_recording.csv"))
    parser.add_argument("--windows", action="store_true",
                        help="60 s windows of 5 min, 1 h and 24 h files")
    parser.add_argument("--against", type=Path, default=None,
                        help="with --windows: another source tree measured in the same run")
    parser.add_argument("--run-s", type=float, default=None,
                        help="with --windows: also a tremor-rig run of this many seconds")
    args = parser.parse_args()
    if args.windows:
        windows(args.against, args.run_s)
        return
    if not args.file.is_file():
        started = time.perf_counter()
        generate(args.file, args.rows)
        print(f"generated {args.file} ({args.rows} rows, "
              f"{args.file.stat().st_size / 1e6:.0f} MB) in {time.perf_counter() - started:.1f} s")
    baseline = measure(args.file, "baseline")
    window = measure(args.file, "window")
    whole = measure(args.file, "whole")
    rows = measure(args.file, "rows")
    print(f"imports alone:                {baseline['s']:6.2f} s  {baseline['peak_mb']:7.0f} MB")
    print(f"3 s run's window, fused:      {window['s']:6.2f} s  {window['peak_mb']:7.0f} MB "
          f"(target <= 10 s)")
    print(f"whole file, columnar:         {whole['s']:6.2f} s  {whole['peak_mb']:7.0f} MB")
    print(f"row by row, 300k rows x 10:   {10 * rows['s']:6.2f} s  (estimate for the file)")
    print(f"ratio whole / window time:    {whole['s'] / window['s']:6.1f}x; memory above "
          f"imports {window['peak_mb'] - baseline['peak_mb']:.0f} MB (window) vs "
          f"{whole['peak_mb'] - baseline['peak_mb']:.0f} MB (whole)")


if __name__ == "__main__":
    main()
