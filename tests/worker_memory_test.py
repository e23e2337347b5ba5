"""A worker that runs job after job keeps its memory flat (issue 21).

Each test runs its jobs in a fresh Python process, as a reused worker of rig.parallel or of
a Dask cluster runs them, and reads that process's resident memory and threads after each
job, with memory that is freed but kept by an allocator handed back first, so that what is
left is what the process still holds: glibc's heap by ``malloc_trim``, and mimalloc's (the
Rerun SDK's Rust allocator, and pyarrow's memory pool) by ``MIMALLOC_PURGE_DELAY=0`` in the
process's environment. mimalloc hands freed pages back 10 ms after they are freed, but
only when a thread next calls it; after a job none does, so 0-11 MB that the job freed
stayed resident, a different amount after each job (spread 2.7-3.4 MB over 300 jobs): two
floors of five jobs each came out 10.5 MB apart with nothing growing, and a CI run failed
on it. With the delay 0 the spread is 0.09 MB. Leaked memory is still allocated, so it is
resident either way.

The leaks these tests guard against are native (Rust) memory that ``tracemalloc`` does
not see: a stream, two threads and 0.7-2 MB a recording written, kept for the life of the
process (rig.rerun_recording._save_with_default_blueprint), and 12 kB a recording of the
blueprint's random view ids, which the SDK interns for ever
(rig.rerun_recording._number_parts). A leak grows linearly with the jobs, so the tests
take the slope of resident memory over the later jobs (the median of the slopes between
every two jobs, which a passing peak does not move), not its level at two places.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]

_MEASURE = r"""
import ctypes, gc, json, os, sys, tempfile
from pathlib import Path

def after_job():
    gc.collect()
    ctypes.CDLL(None).malloc_trim(0)
    with open("/proc/self/statm") as handle:
        resident = int(handle.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20
    return [resident, len(os.listdir("/proc/self/task"))]
"""

_RECORDINGS = _MEASURE + r"""
import numpy as np
from rig.geometry import PlatformGeometry
from rig.rerun_recording import RerunRecording
from rig.urdf_model import URDF_DIR

folder = Path(tempfile.mkdtemp())
t = np.arange(500) / 250.0
rows = []
for job in range(int(sys.argv[1])):
    with RerunRecording(folder / f"{job % 2}.rrd", recording_id=f"job{job}",
                        urdf_dir=URDF_DIR, geometry=PlatformGeometry(),
                        runs=("unsuppressed", "suppressed")) as recording:
        for run in recording.runs:
            recording.log_model(run)
            recording.log_chunk(run, t, {
                "ref_angles": np.zeros((t.size, 3)), "sim_angles": np.zeros((t.size, 3)),
                "servo_angles": np.zeros((t.size, 6)), "motor_current": np.ones((t.size, 6)),
                "platform_pose": np.zeros((t.size, 6))})
        recording.log_metrics({"runs": {}})
    rows.append(after_job())
print(json.dumps(rows))
"""

_RUNS = _MEASURE + r"""
from rig.bundled import SCENARIOS_DIR
from rig.run import run_scenario
from rig.scenario import parse_scenario

rows = []
for job in range(int(sys.argv[1])):
    document = {"name": "job", "seed": job, "duration_s": 3.0,
                "input": {"synthetic": {"frequency_hz": 5, "amplitude_deg": [2, 4, 3],
                                        "duration_s": 3.0, "rate_hz": 200}},
                "outputs": {"rerun": "save", "figures": False}}
    with tempfile.TemporaryDirectory() as folder:
        run_scenario(parse_scenario(document, "job"), SCENARIOS_DIR, Path(folder) / "out")
    rows.append(after_job())
print(json.dumps(rows))
"""


# mimalloc hands freed memory back at once: see the module docstring
_ENVIRONMENT = {"MIMALLOC_PURGE_DELAY": "0"}
_RECORDING_JOBS = 60
_SETTLED = 10  # jobs before the slope is taken: imports, caches and first-use allocations
_LIMIT_KB = 40.0  # a job, the most growth allowed: ~2 kB measured, the old leak 700-2000


def _worker(program: str, jobs: int) -> list[tuple[float, int]]:
    """(resident MB, threads) after each of ``jobs`` jobs, in a fresh process."""
    environment = {**os.environ, **_ENVIRONMENT,
                   "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}
    done = subprocess.run([sys.executable, "-c", program, str(jobs)], cwd=ROOT,
                          env=environment, capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stderr
    return [(resident, threads) for resident, threads in
            json.loads(done.stdout.strip().splitlines()[-1])]


def _slope_kb(rows: list[tuple[float, int]], jobs: slice) -> float:
    """Growth of resident memory over some jobs, kB a job: the median of the slopes
    between every two of them (Theil-Sen), so that one job's passing peak does not tilt it
    as it tilts a least-squares line."""
    resident = np.array([row[0] for row in rows])[jobs] * 1024.0
    job = np.arange(len(rows))[jobs]
    first, second = np.triu_indices(job.size, k=1)
    return float(np.median((resident[second] - resident[first]) / (job[second] - job[first])))


def test_the_slope_is_the_growth_a_job() -> None:
    """The slope of a line with two peaks on it is the line's (a reference for the test
    below)."""
    rows = [(100.0 + 0.25 * job + (9.0 if job in (20, 41) else 0.0), 5) for job in range(60)]
    assert abs(_slope_kb(rows, slice(_SETTLED, None)) - 256.0) < 1e-9


def test_a_worker_writing_recording_after_recording_stays_flat() -> None:
    """60 two-run recordings in one process: no thread more over the last five than over
    jobs 6-10 (the least of each five: a thread still ending does not count), and resident
    memory grows by less than 40 kB a recording over jobs 11-60 (measured: about 2 kB;
    12-17 kB with random blueprint ids, ~2000 kB and two threads with the blueprint's
    stream kept)."""
    rows = _worker(_RECORDINGS, _RECORDING_JOBS)
    threads = [row[1] for row in rows]
    assert min(threads[-5:]) <= min(threads[_SETTLED - 5:_SETTLED]), rows
    assert _slope_kb(rows, slice(_SETTLED, None)) < _LIMIT_KB, rows


def test_a_worker_running_scenarios_with_recordings_keeps_its_threads() -> None:
    """Whole runs with the Rerun recording on, one after another in one process: no more
    threads after the 7th and 8th than after the 2nd and 3rd (the leak left two more a
    job)."""
    rows = _worker(_RUNS, 8)
    assert min(row[1] for row in rows[6:8]) <= min(row[1] for row in rows[1:3]), rows
