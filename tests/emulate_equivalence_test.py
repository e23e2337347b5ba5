"""Emulate mode and runs with devices give the same metrics (to 1e-9) and the same
trajectory.csv bytes as before its per-step work was compiled and its runs streamed
(issues 17 and 21): the values are stored from the main branch before those changes.

Every bundled device through both couplings, emulate mode without a device, two devices
at once, a gimballed gyroscope, and a replay with a device, each 2.6 s (the unsuppressed
and the suppressed run), run in 0.7 s segments (rig.run_stream), so that they cross
segment boundaries, with the force sensor's and the IMUs' noise drawn in chunks of 333.
Besides the CSV's digest, every 25th row of it is kept and compared to 1e-9, so that a
failure says where the trajectories part.

Regenerate the stored values only on purpose (a change meant to alter results):
``python tests/emulate_equivalence_test.py --write``. When main's physics changes (a
merged branch), store them from main's code, as tests/long_run_equivalence_test.py
describes. Stored from main e8a32cf.
"""

from __future__ import annotations

import copy
import hashlib
import json
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from rig.bundled import SCENARIOS_DIR
from rig.run import run_scenario
from rig.scenario import parse_scenario

REFERENCE = Path(__file__).parent / "data" / "emulate_equivalence_reference.json"
DURATION_S = 2.6
ROW_EVERY = 25

_DEVICES = {
    "damper": {"plugin": "viscous-damper", "params": {"damping_exfl_nms_per_rad": 0.1}},
    "absorber": {"plugin": "tuned-absorber", "params": {"mass_kg": 0.05, "frequency_hz": 5}},
    "gyroscope": {"plugin": "gyroscope", "params": {"spin_inertia_kgm2": 3.0e-5,
                                                    "spin_rpm": 20000, "spin_axis": "x"}},
    "wflc": {"plugin": "active-wflc", "params": {"estimator": "wflc",
                                                 "gain_nms_per_rad": 0.3,
                                                 "max_torque_nm": 0.5}},
}
_BASE: dict[str, Any] = {
    "seed": 4, "duration_s": DURATION_S, "mode": "emulate",
    "input": {"synthetic": {"frequency_hz": 5, "amplitude_deg": [2, 4, 3],
                            "duration_s": DURATION_S + 1, "rate_hz": 200}},
    "outputs": {"rerun": "off", "figures": False},
}


def _case(name: str, **changes: Any) -> dict[str, Any]:
    scenario = copy.deepcopy(_BASE)
    scenario["name"] = f"eq-{name}"
    scenario.update(changes)
    return scenario


CASES: dict[str, dict[str, Any]] = {
    **{f"{device}_{coupling}": _case(f"{device}-{coupling}", devices=[_DEVICES[device]],
                                     emulate={"coupling": coupling})
       for device in _DEVICES for coupling in ("sensor", "ideal")},
    "no_device": _case("no-device"),
    "two_devices": _case("two", devices=[_DEVICES["damper"], _DEVICES["gyroscope"]]),
    "gimbal_gyroscope": _case("gimbal", devices=[{
        "plugin": "gyroscope", "params": {"gimbal": True, "spin_rpm": 20000}}],
        emulate={"coupling": "ideal"}),
    "replay_with_damper": _case("replay-damper", mode="replay",
                                replay={"allow_devices": True},
                                devices=[_DEVICES["damper"]]),
}


def _run(case: str, out: Path) -> dict[str, Any]:
    summary = run_scenario(parse_scenario(CASES[case], case), SCENARIOS_DIR, out)
    digests, rows = {}, {}
    for run in summary["runs"]:
        text = (out / run / "trajectory.csv").read_bytes()
        digests[run] = hashlib.sha256(text).hexdigest()
        table = np.loadtxt(out / run / "trajectory.csv", delimiter=",", skiprows=1)
        rows[run] = table[::ROW_EVERY].tolist()
    return {"metrics": json.loads((out / "metrics.json").read_text()),
            "trajectory_sha256": digests, "trajectory_rows": rows}


@pytest.mark.parametrize("case", sorted(CASES))
def test_same_metrics_and_trajectory_as_before(
    case: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
    assert_json_close: Callable[[Any, Any, str], None],
) -> None:
    import rig.device_imu
    import rig.emulate
    import rig.force_sensor
    import rig.run_stream

    monkeypatch.setattr(rig.run_stream, "SEGMENT_S", 0.7)
    # the sensor's and the IMUs' noise drawn in small chunks, across the segments
    monkeypatch.setattr(rig.force_sensor, "NOISE_CHUNK", 333)
    monkeypatch.setattr(rig.device_imu, "NOISE_CHUNK", 333)
    segments: list[int] = []
    segment = rig.emulate.DeviceRun.segment

    def counted(run: Any, command: Any, *args: Any, **kwargs: Any) -> Any:
        segments.append(command.t.size)
        return segment(run, command, *args, **kwargs)

    monkeypatch.setattr(rig.emulate.DeviceRun, "segment", counted)
    stored = json.loads(REFERENCE.read_text())[case]
    found = json.loads(json.dumps(_run(case, tmp_path / "out")))
    # each emulate run, and a replay's run with the device, simulated in 700-step
    # segments (0.7 s at 1 kHz)
    runs = len(found["trajectory_sha256"]) if CASES[case]["mode"] == "emulate" else 1
    assert segments == [700, 700, 700, 500] * runs
    assert_json_close(found["trajectory_rows"], stored["trajectory_rows"], f"{case}.rows")
    assert_json_close(found["metrics"], stored["metrics"], case)
    assert found["trajectory_sha256"] == stored["trajectory_sha256"]


if __name__ == "__main__" and sys.argv[1:] == ["--write"]:
    import tempfile

    with tempfile.TemporaryDirectory() as folder:
        values = {case: _run(case, Path(folder) / case) for case in CASES}
    REFERENCE.write_text(json.dumps(values, indent=1, sort_keys=True) + "\n")
    print(f"wrote {REFERENCE}")
