"""The same scenario and seed give the same bytes; the Rerun recording the same data.

README ("Deterministic outputs") says which bytes of recording.rrd differ between two runs
and why: Rerun stamps ids and wall-clock times into every recording. Every other file is
compared byte for byte; the two recordings with ``rerun rrd compare --unordered``, which
compares their contents (entities, timelines, values) and ignores only the log_time timeline
and the order of the chunks (the SDK's background batcher cuts chunks at times of its own).
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from rig.cli import main

SCENARIO = """\
name: twice
seed: 7
duration_s: 1.1
replay: {ramp_s: 0.1, settle_s: 0.1}
rig: {actuator: {kind: ideal}}
input:
  synthetic: {frequency_hz: 5, amplitude_deg: 2, duration_s: 1.1, rate_hz: 200, noise_deg: 0.1}
outputs: {rerun: save, figures: false}
"""


def test_two_runs_give_the_same_bytes_and_the_same_recording(tmp_path: Path) -> None:
    scenario = tmp_path / "twice.yaml"
    scenario.write_text(SCENARIO)
    for out in ("one", "two"):
        assert main(["run", str(scenario), "--out", str(tmp_path / out)]) == 0
    files = sorted(path.relative_to(tmp_path / "one")
                   for path in (tmp_path / "one").rglob("*") if path.is_file())
    assert Path("recording.rrd") in files and Path("metrics.json") in files
    for relative in files:
        if relative.name != "recording.rrd":
            assert (tmp_path / "one" / relative).read_bytes() == \
                (tmp_path / "two" / relative).read_bytes(), relative
    rerun = Path(sys.executable).with_name("rerun")
    recordings = [str(tmp_path / out / "recording.rrd") for out in ("one", "two")]
    compared = subprocess.run([str(rerun), "rrd", "compare", "--unordered", *recordings],
                              capture_output=True, text=True, timeout=120)
    assert compared.returncode == 0, compared.stderr
