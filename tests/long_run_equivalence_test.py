"""Runs give the same metrics (to 1e-9) and the same trajectory.csv bytes as before the
streaming recorder (issue 21): the values are stored from the main branch before it.

Regenerate the stored values only on purpose (a change meant to alter results):
``python tests/long_run_equivalence_test.py --write``. When main's physics changes (a
merged branch), store them from main's code, not this branch's: ``git archive main rig
plugins | tar -x -C DIR && ln -s plugins DIR/rig_plugins``, then run the module with
``--write`` with DIR first on ``sys.path`` and the editable install's finder removed from
``sys.meta_path`` (as benchmarks/long_run_memory.py does for ``--baseline``). Stored from
branch issue-14 at 17b3f59 (main a14e7d9 plus the device-coupling issue, without this
issue's recorder).
"""

from __future__ import annotations

import hashlib
import json
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

from rig.bundled import SCENARIOS_DIR
from rig.run import run_scenario
from rig.scenario import parse_scenario

REFERENCE = Path(__file__).parent / "data" / "long_run_reference.json"

_SYNTHETIC = {"frequency_hz": 5, "amplitude_deg": [2, 4, 3], "duration_s": 8, "rate_hz": 200}
CASES: dict[str, dict[str, Any]] = {
    "synthetic_replay": {
        "name": "eq-synthetic", "seed": 1, "duration_s": 8.0,
        "input": {"synthetic": _SYNTHETIC, "voluntary": {"amplitude_deg": 5,
                                                        "frequency_hz": 0.3}},
        "outputs": {"rerun": "off", "figures": False},
    },
    "recording_replay": {  # abad unobservable: NaN reference columns
        "name": "eq-recording", "seed": 0, "duration_s": 6.0,
        "input": {"recording": {"path": "bundled:pdkit_cloudupdrs/"
                                        "subject2458_rest_left_hand.csv",
                                "format": "pdkit"}},
        "outputs": {"rerun": "off", "figures": False},
    },
    "digital_replay": {  # a sampled controller, an output rate of 200 Hz (stride 5)
        "name": "eq-digital", "seed": 3, "duration_s": 5.0,
        "rig": {"actuator": {"kind": "dc_motor", "controller": "digital",
                             "control_hz": 1000}},
        "input": {"synthetic": {**_SYNTHETIC, "duration_s": 5}},
        "outputs": {"rerun": "off", "figures": False, "sample_hz": 200},
    },
}


COMMAND_CASES: dict[str, dict[str, Any]] = {
    policy: {"name": f"eq-{policy}", "seed": 2, "duration_s": 6.0,
             "replay": {"on_unreachable": policy},
             "input": {"synthetic": {**_SYNTHETIC, "amplitude_deg": [10, 22, 14],
                                     "duration_s": 6}}}
    for policy in ("clip",)
}
"""Replay commands that reach out of the workspace: the stored digests of their arrays."""


def _command_digest(case: str) -> dict[str, Any]:
    import numpy as np

    from rig.scenario_objects import (
        build_command,
        build_geometry,
        build_input,
        build_world_settings,
    )

    scenario = parse_scenario(COMMAND_CASES[case], case)
    command = build_command(scenario, build_geometry(scenario), build_world_settings(scenario),
                            build_input(scenario, SCENARIOS_DIR))
    arrays = [command.t, command.reference, command.trajectory.t, command.trajectory.angles,
              command.trajectory.rates, command.trajectory.accelerations,
              command.clipping.times, command.clipping.scale]
    digest = hashlib.sha256(b"".join(np.ascontiguousarray(a).tobytes() for a in arrays))
    return {"sha256": digest.hexdigest(), "crop_s": command.crop_s,
            "clipped": command.clipping.count}


def _run(case: str, out: Path) -> dict[str, Any]:
    summary = run_scenario(parse_scenario(CASES[case], case), SCENARIOS_DIR, out)
    digests = {run: hashlib.sha256((out / run / "trajectory.csv").read_bytes()).hexdigest()
               for run in summary["runs"]}
    return {"metrics": json.loads((out / "metrics.json").read_text()),
            "trajectory_sha256": digests}


@pytest.mark.parametrize("case", sorted(CASES))
def test_same_metrics_and_trajectory_bytes_as_before(
    case: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
    assert_json_close: Callable[[Any, Any, str], None],
) -> None:
    # short segments and blocks, so that these short runs cross many of each
    import rig.run_stream
    import rig.streaming_metrics

    monkeypatch.setattr(rig.run_stream, "SEGMENT_S", 1.3)
    monkeypatch.setattr(rig.streaming_metrics, "BLOCK_SAMPLES", 777)
    stored = json.loads(REFERENCE.read_text())[case]
    found = _run(case, tmp_path / "out")
    assert found["trajectory_sha256"] == stored["trajectory_sha256"]
    assert_json_close(found["metrics"], stored["metrics"], case)


@pytest.mark.parametrize("case", sorted(COMMAND_CASES))
def test_same_replay_command_as_before(case: str) -> None:
    stored = json.loads(REFERENCE.read_text())["commands"][case]
    found = json.loads(json.dumps(_command_digest(case)))
    assert found == stored


if __name__ == "__main__" and sys.argv[1:] == ["--write"]:
    import tempfile

    with tempfile.TemporaryDirectory() as folder:
        values: dict[str, Any] = {case: _run(case, Path(folder) / case) for case in CASES}
    values["commands"] = {case: _command_digest(case) for case in COMMAND_CASES}
    REFERENCE.write_text(json.dumps(values, indent=1, sort_keys=True) + "\n")
    print(f"wrote {REFERENCE}")
