"""Memory and time of a run against its duration (issue 21), and of jobs run one after
another in one worker process.

    nice -n 10 python benchmarks/long_run_memory.py [--durations 30 300 3600]
        [--baseline SOURCE_TREE] [--baseline-durations 30 300] [--jobs 6]
        [--case replay|emulate-device|recording] [--source SOURCE_TREE]

Each duration is a synthetic replay (5 Hz tremor on three axes, the paper's rig and DC
motors at 1 kHz, outputs at 250 Hz) with every output on: trajectory.csv, the Rerun
recording saved, the figures and report.html. ``--case emulate-device`` runs instead the
same input in emulate mode with the bundled viscous damper (coupled through the force
sensor): the unsuppressed and the suppressed run, both emulate mode. ``--case recording``
replays a recording instead: the same tremor read by a simulated IMU with gyroscope
(benchmarks/tremor_recording.py, at 200 Hz), written once in our csv format by a process
of its own, as long as the longest run and 10 s more; each run reads the part it needs,
fuses it (so the fusion's memory, which grows with the recording, is in the peak) and
replays its tremor band (``motion: tremor``: over an hour the heading about gravity, which
the accelerometer cannot observe, drifts out of the rig's reach). Each
runs in a fresh process, which prints its peak resident memory (``ru_maxrss``), wall time, the
real-time factor (simulated seconds per wall second) and the sizes of what it wrote.
``--baseline`` runs the same scenario with another source tree of tremor-rig for
``--baseline-durations``, side by side (a folder holding ``rig/`` and ``rig_plugins/``:
``git archive main rig plugins | tar -x -C DIR && ln -s plugins DIR/rig_plugins``), so
the ratios are measured on the same loaded machine. ``--source`` makes the rows marked
"this" import another tree too (a snapshot of a commit, made the same way, so that a run
of an hour is not changed by edits to the working tree while it runs). ``--jobs N`` then
runs N 30 s jobs one after another in one process (as a reused worker of
``rig.parallel`` or Dask runs them) and prints its resident memory after each, after
glibc's ``malloc_trim`` (``--trace``: and Python's heap, by tracemalloc).

Targets: peak memory flat within 100 MB from 30 s to 1 h; the real-time factor
unchanged (within the machine's noise) across durations and against the baseline.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

from source_tree import PREAMBLE

_SOURCE = PREAMBLE + r"""
import rig
print(f"  rig from {os.path.dirname(rig.__file__)}", file=sys.stderr, flush=True)
"""

_CHILD = _SOURCE + r"""
import json, resource, sys, tempfile, time
from pathlib import Path
from rig.bundled import SCENARIOS_DIR
from rig.run import run_scenario
from rig.scenario import parse_scenario

duration = float(sys.argv[1])
document = {
    "name": "long-run", "seed": 1, "duration_s": duration,
    "input": {"synthetic": {"frequency_hz": 5, "amplitude_deg": [2, 4, 3],
                            "duration_s": duration, "rate_hz": 200}},
    "outputs": {"rerun": "save", "figures": True, "sample_hz": 250},
}
if sys.argv[2:3] == ["recording"]:
    # the tremor band: over an hour the heading, which gravity does not observe, drifts
    # out of the rig's reach (the run refuses it and says so)
    document["input"] = {"recording": {"path": sys.argv[3], "format": "csv",
                                       "motion": "tremor"}}
if sys.argv[2:] == ["emulate-device"]:
    document.update(mode="emulate", devices=[
        {"plugin": "viscous-damper", "params": {"damping_exfl_nms_per_rad": 0.1}}])
def resident_mb():
    with open("/proc/self/statm") as handle:
        return int(handle.read().split()[1]) * 4096 / 2**20

last = [0.0]
def progress(phase, fraction):  # a trace of resident memory, on stderr, every 60 s
    now = time.perf_counter()
    if now - last[0] > 60.0 or fraction == 1.0:
        last[0] = now
        print(f"  {duration:g} s run: {phase} {100 * fraction:.0f} %, resident "
              f"{resident_mb():.0f} MB, peak so far "
              f"{resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MB",
              file=sys.stderr, flush=True)

with tempfile.TemporaryDirectory() as folder:
    out = Path(folder) / "out"
    start = time.perf_counter()
    run_scenario(parse_scenario(document, "long-run"), SCENARIOS_DIR, out,
                 progress=progress if duration > 300 else None)
    wall = time.perf_counter() - start
    sizes = {path.name: path.stat().st_size for path in out.rglob("*") if path.is_file()}
    figures = sum(size for name, size in sizes.items() if name.endswith(".png"))
print(json.dumps({
    "duration_s": duration,
    "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
    "wall_s": wall, "realtime_factor": duration / wall,
    "trajectory_mb": sizes.get("trajectory.csv", 0) / 1e6,
    "recording_mb": sizes.get("recording.rrd", 0) / 1e6,
    "report_kb": sizes.get("report.html", 0) / 1e3, "figures_kb": figures / 1e3}))
"""

_RECORDING = _SOURCE + f"""
sys.path.insert(1, {str(Path(__file__).resolve().parent)!r})  # this folder's helper
""" + r"""
from tremor_recording import write_tremor_recording
print(write_tremor_recording(sys.argv[2], float(sys.argv[1])))
"""

_JOBS = _SOURCE + r"""
import ctypes, gc, json, os, sys, tempfile, time
from pathlib import Path
from rig.bundled import SCENARIOS_DIR
from rig.run import run_scenario
from rig.scenario import parse_scenario

def resident_mb():
    with open("/proc/self/statm") as handle:
        return int(handle.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20

jobs, duration, rerun, trace = int(sys.argv[1]), float(sys.argv[2]), sys.argv[3], sys.argv[4]
document = {
    "name": "job", "seed": 1, "duration_s": duration,
    "input": {"synthetic": {"frequency_hz": 5, "amplitude_deg": [2, 4, 3],
                            "duration_s": duration, "rate_hz": 200}},
    "outputs": {"rerun": rerun, "figures": True},
}
if trace == "trace":  # Python's heap (numpy's arrays included), apart from native memory
    import tracemalloc
    tracemalloc.start()
rows = []
for job in range(jobs):
    start = time.process_time()
    with tempfile.TemporaryDirectory() as folder:
        run_scenario(parse_scenario({**document, "seed": job}, "job"), SCENARIOS_DIR,
                     Path(folder) / "out")
    cpu = time.process_time() - start
    gc.collect()
    ctypes.CDLL(None).malloc_trim(0)  # glibc: heap freed but kept by the allocator returned
    rows.append({"resident_mb": resident_mb(), "cpu_s": cpu,
                 "threads": len(os.listdir("/proc/self/task")),
                 "traced_mb": (tracemalloc.get_traced_memory()[0] / 2**20
                               if trace == "trace" else None)})
print(json.dumps(rows))
"""

WARM_UP_JOBS = 5
"""Jobs left out of the slope: the first ones fill caches (numba, matplotlib, the SDK)."""


def slope_per_job(values: list[float], skip: int = WARM_UP_JOBS) -> float:
    """Least-squares slope of ``values`` against job number, after the first ``skip``."""
    tail = values[skip:] if len(values) - skip >= 2 else values
    count = len(tail)
    mean_x, mean_y = (count - 1) / 2.0, sum(tail) / count
    covariance = sum((x - mean_x) * (y - mean_y) for x, y in enumerate(tail))
    return covariance / sum((x - mean_x) ** 2 for x in range(count))


def _jobs_report(label: str, rows: list[dict]) -> None:
    resident = [row["resident_mb"] for row in rows]
    threads = [row["threads"] for row in rows]
    cpu = [row["cpu_s"] for row in rows]
    print(f"{label}: job  resident_MB  threads  cpu_s")
    for job, row in enumerate(rows, start=1):
        print(f"{label}: {job:>3}  {row['resident_mb']:>11.1f}  {row['threads']:>7}  "
              f"{row['cpu_s']:>5.2f}" + (f"  traced {row['traced_mb']:.2f} MB"
                                         if row["traced_mb"] is not None else ""))
    skip = min(WARM_UP_JOBS, len(rows) - 2) if len(rows) > 2 else 0
    print(f"{label}: slope over jobs {skip + 1}-{len(rows)}: "
          f"{1000 * slope_per_job(resident, skip):+.0f} kB/job resident, "
          f"{slope_per_job([float(t) for t in threads], skip):+.2f} threads/job; "
          f"job {skip + 1} -> {len(rows)}: {resident[skip]:.1f} -> {resident[-1]:.1f} MB; "
          f"mean cpu {sum(cpu[skip:]) / len(cpu[skip:]):.2f} s/job", flush=True)


def _run(code: str, args: list[str], source: str | None) -> str:
    environment = dict(os.environ)
    environment.pop("TREMOR_RIG_SOURCE", None)
    if source is not None:
        environment["TREMOR_RIG_SOURCE"] = source
    done = subprocess.run([sys.executable, "-c", code, *args], stdout=subprocess.PIPE,
                          text=True, env=environment, check=False)
    if done.returncode != 0:
        raise SystemExit(f"the {args} run failed (its error is above)")
    return done.stdout.strip().splitlines()[-1]


def _row(label: str, figures: dict) -> str:
    return (f"{label:<9} {figures['duration_s']:>7.0f} {figures['peak_rss_mb']:>9.0f} "
            f"{figures['wall_s']:>8.1f} {figures['realtime_factor']:>6.2f} "
            f"{figures['trajectory_mb']:>9.1f} {figures['recording_mb']:>9.1f} "
            f"{figures['report_kb']:>7.1f} {figures['figures_kb']:>8.0f}")


def main(scratch: str) -> None:
    """The benchmark; ``scratch``: a temporary folder for the recording case's file."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--durations", type=float, nargs="*", default=[30.0, 300.0, 3600.0])
    parser.add_argument("--baseline", help="another tremor-rig source tree to compare with")
    parser.add_argument("--baseline-durations", type=float, nargs="+", default=[30.0, 300.0])
    parser.add_argument("--jobs", type=int, default=0,
                        help="then run this many jobs one after another in one process")
    parser.add_argument("--job-duration", type=float, default=30.0,
                        help="simulated seconds of each of those jobs")
    parser.add_argument("--jobs-rerun", nargs="+", choices=("save", "off"), default=["save"],
                        help="the jobs' outputs.rerun, one series of jobs each")
    parser.add_argument("--case", choices=("replay", "emulate-device", "recording"),
                        default="replay")
    parser.add_argument("--source", help="the source tree the rows marked 'this' import")
    parser.add_argument("--trace", action="store_true",
                        help="with --jobs: also trace Python's heap (slower)")
    options = parser.parse_args()
    print(f"case: {options.case}")
    print(f"{'code':<9} {'sim_s':>7} {'peak_MB':>9} {'wall_s':>8} {'RTF':>6} "
          f"{'csv_MB':>9} {'rrd_MB':>9} {'html_kB':>7} {'png_kB':>8}")
    rows = []
    case = [options.case]
    if options.case == "recording" and options.durations:
        longest = max(options.durations) + 10.0
        path = os.path.join(scratch, "imu.csv")
        _run(_RECORDING, [str(longest), path], options.source)
        case.append(path)
        print(f"recording: {longest:g} s at 200 Hz, {os.path.getsize(path) / 1e6:.1f} MB")
    for duration in options.durations:
        if options.baseline and duration in options.baseline_durations:
            before = json.loads(_run(_CHILD, [str(duration), *case], options.baseline))
            print(_row("baseline", before), flush=True)
        figures = json.loads(_run(_CHILD, [str(duration), *case], options.source))
        rows.append(figures)
        print(_row("this", figures), flush=True)
        if options.baseline and duration in options.baseline_durations:
            print(f"{'':<9} {'':>7} {figures['peak_rss_mb'] / before['peak_rss_mb']:>8.2f}x "
                  f"{'':>8} {figures['realtime_factor'] / before['realtime_factor']:>5.2f}x"
                  "  (this / baseline)", flush=True)
    if len(rows) > 1:
        spread = max(r["peak_rss_mb"] for r in rows) - min(r["peak_rss_mb"] for r in rows)
        speeds = [r["realtime_factor"] for r in rows]
        print(f"peak memory spread over {rows[0]['duration_s']:g}-{rows[-1]['duration_s']:g} s:"
              f" {spread:.0f} MB (target <= 100); real-time factor "
              f"{min(speeds):.2f}-{max(speeds):.2f}")
    if options.jobs:
        for rerun in options.jobs_rerun:
            for label, source in (("baseline", options.baseline), ("this", options.source)):
                if label == "baseline" and not options.baseline:
                    continue
                rows = json.loads(_run(_JOBS, [str(options.jobs), str(options.job_duration),
                                               rerun, "trace" if options.trace else "-"],
                                       source))
                _jobs_report(f"{label} rerun={rerun}", rows)

if __name__ == "__main__":
    with tempfile.TemporaryDirectory() as scratch:
        main(scratch)
