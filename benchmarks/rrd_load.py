"""Does a recording.rrd load the way the Rerun viewer loads it, and at what cost (issue 21).

    nice -n 10 python benchmarks/rrd_load.py RECORDING.rrd [...]
    nice -n 10 python benchmarks/rrd_load.py --make-hour DIR [--hours 1]

For each file: its size; ``rerun rrd verify`` (decodes every message and chunk, as the
viewer does when it opens the file); ``rerun rrd stats`` (rows, chunks, compressed and
decoded bytes of the recording store, from the footer's chunk index); then, each in a
fresh process, with its wall time and peak resident memory: the whole store decoded into
memory (``RrdReader(path).stream().collect()``, the store a viewer holds), the lazy store
from the footer's index (``RrdReader(path).store()``, what a viewer reads on demand), and
one wrist channel read back from the decoded store (samples, time span, spacing).

``--make-hour DIR`` writes DIR/recording.rrd as an hour-long replay writes it, without
simulating the hour (46 min of wall time on the development machine): a 10 s synthetic
replay (the benchmark's: 5 Hz tremor, outputs at 250 Hz) is simulated once, and its
output samples are handed to the run's own Rerun recorder (rig.rerun_observer) 360 times,
10 s later each time, in the chunks of 2 500 samples a streamed run hands it (one
segment of rig.run_stream), with the context of a run of an hour: the same entities,
rates, decimation (rig.rerun_observer.LONG_RUN_HZ), chunking and flushes as the hour's
own recording; only the values repeat every 10 s.

What the viewer draws is checked by benchmarks/rrd_render.py (the web viewer in headless
Chromium); its frame rate with 180 000 points a series on a GPU is not measured here.
"""

from __future__ import annotations

import argparse
import json
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

_LOAD = r"""
import json, resource, sys, time
import pyarrow as pa
from rerun.chunk import RrdReader

path, how = sys.argv[1], sys.argv[2]
start = time.perf_counter()
reader = RrdReader(path)
if how == "lazy":
    store = reader.store()
    wall = time.perf_counter() - start
    summary = {}
else:
    store = reader.stream().collect()
    wall = time.perf_counter() - start
    summary = {"peak_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}
    del store
    times = []
    for chunk in reader.stream().filter(content="/unsuppressed/wrist/exfl_deg",
                                        has_timeline="sim_time"):
        batch = chunk.to_record_batch()
        if "Scalars:scalars" in batch.schema.names:
            times += list(batch.column("sim_time").cast(pa.int64()).to_numpy() * 1e-9)
    times.sort()
    steps = [b - a for a, b in zip(times, times[1:])]
    summary |= {"exfl_samples": len(times), "first_s": times[0], "last_s": times[-1],
               "step_min_s": min(steps), "step_max_s": max(steps)}
peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
print(json.dumps({"wall_s": wall, "peak_mb": peak, "stores": len(reader.recordings()),
                  "blueprints": len(reader.blueprints()), **summary}))  # collect's own peak
"""

_TOOL = r"""
import json, resource, subprocess, sys, time
start = time.perf_counter()
done = subprocess.run(sys.argv[1:], capture_output=True, text=True, check=False)
print(json.dumps({"wall_s": time.perf_counter() - start, "returncode": done.returncode,
                  "peak_mb": resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024,
                  "output": done.stdout + done.stderr}))
"""

_MAKE = r"""
import sys
from dataclasses import replace
from pathlib import Path
from rig.bundled import SCENARIOS_DIR
from rig.rerun_observer import RerunObserver
from rig.run import simulate_scenario_run
from rig.run_records import RunContext
from rig.scenario import parse_scenario
from rig.scenario_objects import build_geometry, build_world_settings

out, hours = Path(sys.argv[1]), float(sys.argv[2])
SEGMENT_S = 10.0
def scenario(duration):
    return parse_scenario({
        "name": "long-run", "seed": 1, "duration_s": duration,
        "input": {"synthetic": {"frequency_hz": 5, "amplitude_deg": [2, 4, 3],
                                "duration_s": duration, "rate_hz": 200}},
        "outputs": {"rerun": "save", "figures": True, "sample_hz": 250}}, "long-run")
segment, _ = simulate_scenario_run(scenario(SEGMENT_S), SCENARIOS_DIR, "unsuppressed")
hour = scenario(3600.0 * hours)
settings = build_world_settings(hour)
context = RunContext(hour, "long-run", SCENARIOS_DIR, out, ("unsuppressed",),
                     build_geometry(hour), settings, round(settings.physics_hz / 250))
per_segment = segment.t.size
segments = round(3600.0 * hours / SEGMENT_S)
observer = RerunObserver("save")
observer.tremor_rig_run_start(context=context)
for k in range(segments):
    observer.tremor_rig_run_chunk(
        context=context, run="unsuppressed", chunk=replace(segment, t=segment.t + k * SEGMENT_S),
        first_index=k * per_segment, run_samples=segments * per_segment)
observer.tremor_rig_run_end(context=context, metrics={"runs": {"unsuppressed": segment.metrics}})
print(f"{segments} segments of {per_segment} output samples recorded", file=sys.stderr)
"""


def _python(code: str, *args: str) -> dict:
    done = subprocess.run([sys.executable, "-c", code, *args], stdout=subprocess.PIPE,
                          text=True, check=False)
    if done.returncode != 0:
        raise SystemExit(f"{args}: failed (its error is above)")
    return json.loads(done.stdout.strip().splitlines()[-1])


def _stat(output: str, name: str) -> str:
    found = re.search(rf"^\s*{re.escape(name)} = (.+)$", output, re.MULTILINE)
    return found.group(1).strip() if found else "?"


def check(path: Path) -> None:
    """Print the checks of one file."""
    # the `rerun` command (a small launcher of the CLI binary, which is what is measured),
    # not ``python -m rerun``, which imports the SDK first (125 MB of its own)
    rerun = [shutil.which("rerun") or "rerun", "rrd"]
    print(f"{path}: {path.stat().st_size / 1e6:.1f} MB")
    verify = _python(_TOOL, *rerun, "verify", str(path))
    print(f"  rerun rrd verify: exit {verify['returncode']}, {verify['wall_s']:.1f} s, "
          f"peak {verify['peak_mb']:.0f} MB: {verify['output'].strip().splitlines()[-1]}")
    stats = _python(_TOOL, *rerun, "stats", str(path))
    text = stats["output"]
    recording = text[text.find("StoreId(Recording"):]
    print(f"  rerun rrd stats: exit {stats['returncode']}, {stats['wall_s']:.1f} s, peak "
          f"{stats['peak_mb']:.0f} MB: {_stat(text, 'num_chunks')} chunks, "
          f"{_stat(text, 'num_rows')} rows in all; recording store: "
          f"{_stat(recording, 'num_chunks_indexed')} chunks indexed, "
          f"{_stat(recording, 'num_entity_paths')} entities, "
          f"{_stat(recording, 'chunk_byte_size_total (native)')} compressed, "
          f"{_stat(recording, 'chunk_byte_size_uncompressed_total')} decoded; "
          + ("every timeline of every chunk sorted"
             if "every timeline on every chunk is sorted" in text else "UNSORTED chunks"))
    for how, label in (("collect", "whole store decoded in memory"),
                       ("lazy", "lazy store from the footer's index")):
        loaded = _python(_LOAD, str(path), how)
        line = (f"  {label}: {loaded['wall_s']:.1f} s, peak {loaded['peak_mb']:.0f} MB, "
                f"{loaded['stores']} recording, {loaded['blueprints']} blueprint")
        if how == "collect":
            line += (f"; /unsuppressed/wrist/exfl_deg: {loaded['exfl_samples']} samples, "
                     f"{loaded['first_s']:.3f}-{loaded['last_s']:.3f} s, "
                     f"{1e3 * loaded['step_min_s']:.3f}-{1e3 * loaded['step_max_s']:.3f} ms apart")
        print(line, flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("paths", nargs="*", type=Path)
    parser.add_argument("--make-hour", type=Path, metavar="DIR",
                        help="write DIR/recording.rrd as an hour-long replay's recorder does")
    parser.add_argument("--hours", type=float, default=1.0)
    options = parser.parse_args()
    paths = list(options.paths)
    if options.make_hour is not None:
        start = time.perf_counter()
        _python(_MAKE + "\nprint('{}')", str(options.make_hour), str(options.hours))
        print(f"wrote {options.make_hour / 'recording.rrd'} in "
              f"{time.perf_counter() - start:.0f} s")
        paths.append(options.make_hour / "recording.rrd")
    for path in paths:
        check(path)


if __name__ == "__main__":
    main()
