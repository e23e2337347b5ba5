"""Scenario files: every bundled scenario runs; bad input gets one clear line and no output."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from rig.bundled import DATA_DIR, SCENARIOS_DIR, resolve_data_path
from rig.cli import main
from rig.report import TRAJECTORY_FIRST_COLUMNS
from rig.run import run_scenario
from rig.scenario import load_scenario

ROOT = Path(__file__).resolve().parent.parent
SCENARIOS = sorted((SCENARIOS_DIR).glob("*.yaml"))
DATA = DATA_DIR


def _short(path: Path):
    scenario, folder = load_scenario(path)
    if scenario.mode == "workspace":
        workspace = scenario.workspace.model_copy(update={"resolution_deg": 3.0,
                                                          "tolerance_deg": 0.1})
        return scenario.model_copy(update={"workspace": workspace}), folder
    return scenario.model_copy(update={"duration_s": 3.0}), folder


# Each bundled scenario's headline figure, run 3 s as above, within a stated band. The
# bands hold what the rig achieves with a margin for tuning changes; a lost axis, a sign
# or a factor of two in the chain leaves them. Tracking: Pearson r (paper eq. 25) and the
# tremor-band amplitude ratio sim / ref. Devices: the tremor-band power the suppressed run
# keeps of the unsuppressed one, in dB (negative: less tremor). Workspace: tilt limits.
TRACKING = {  # scenario: {axis: (lowest r, amplitude ratio band)}
    "emulate_no_device": dict.fromkeys(("abad", "exfl", "supr"), (0.999, (0.95, 1.02))),
    "synthetic_5hz_replay": dict.fromkeys(("abad", "exfl", "supr"), (0.995, (0.95, 1.02))),
    "synthetic_sweep_1_12hz": dict.fromkeys(("abad", "exfl", "supr"), (0.999, None)),
    # ParaDigMa's EX/FL carries no tremor-band power above the metrics' floor in these 3 s
    # since the recording is fused as a quaternion orientation (the ratio is None): r only
    "paper_paradigma_ppp": {"abad": (0.99, (0.9, 1.02)), "exfl": (0.999, None),
                            "supr": (0.995, (0.93, 1.02))},
    "paper_pdkit_2458_left": {"exfl": (0.99, (0.93, 1.02)), "supr": (0.995, (0.93, 1.02))},
    "paper_pdkit_2458_right": {"exfl": (0.99, (0.93, 1.02)), "supr": (0.995, (0.93, 1.02))},
}
KEPT_DB = {  # device scenario: {axis: band of 10 log10(suppressed / unsuppressed power)}
    # the active orthosis's estimator locks on less surely with its IMU's noise and the
    # force/torque sensor's lag: EX/FL and SU/PR move by several dB with rounding-level
    # changes of the run (docs/devices-on-the-rig.md), so their bands are wide
    "device_active_wflc": {"abad": (-22, -10), "exfl": (-20, -4), "supr": (-25, -5)},
    "device_gyroscope": {"abad": (-8, -2.5), "exfl": (-25, -13), "supr": (-1.5, 1.5)},
    "device_tuned_absorber": {"abad": (-8, -3), "exfl": (-7, -2.5), "supr": (-1, 1)},
    "device_viscous_damper": {"abad": (-13, -6), "exfl": (-11, -5), "supr": (-15, -8)},
}


def _check_headline(stem: str, document: dict) -> None:
    if stem == "workspace_map":
        limits = document["tilt_limits_deg"]
        assert 18.0 <= -limits["abad"][0] <= 25.0 and 18.0 <= limits["abad"][1] <= 25.0
        assert -24.0 <= limits["exfl"][0] <= -18.0 and 25.0 <= limits["exfl"][1] <= 32.0
        assert 80.0 <= document["supr_capacity_center_deg"] <= 90.0
        return
    assert stem in TRACKING or stem in KEPT_DB, f"{stem}: give its headline band here"
    for axis, (lowest_r, ratio_band) in TRACKING.get(stem, {}).items():
        entry = document["runs"]["unsuppressed"]["axes"][axis]
        assert entry["pearson_r"] >= lowest_r, (stem, axis, entry["pearson_r"])
        if ratio_band is not None:
            ratio = entry["tremor_band_amplitude_ratio"]
            assert ratio_band[0] <= ratio <= ratio_band[1], (stem, axis, ratio)
    for axis, (low, high) in KEPT_DB.get(stem, {}).items():
        entry = document["suppression"][axis]
        kept = 10 * np.log10(entry["tremor_band_power_suppressed_deg2"]
                             / entry["tremor_band_power_unsuppressed_deg2"])
        assert low <= kept <= high, (stem, axis, kept)


def test_there_are_scenarios_for_every_bundled_recording() -> None:
    recordings = set()
    for path in SCENARIOS:
        scenario, folder = load_scenario(path)
        if scenario.input is not None and scenario.input.recording is not None:
            recordings.add(resolve_data_path(scenario.input.recording.path, folder).resolve())
    bundled = {p.resolve() for p in DATA.rglob("*.csv") if "classification" not in p.name}
    assert bundled <= recordings


@pytest.mark.parametrize("path", SCENARIOS, ids=[p.stem for p in SCENARIOS])
def test_every_scenario_validates_and_runs(path: Path, tmp_path: Path) -> None:
    assert main(["validate", str(path)]) == 0
    scenario, folder = _short(path)
    out = tmp_path / "out"
    summary = run_scenario(scenario, folder, out, source=str(path), rerun="off")
    assert (out / "scenario.yaml").is_file()
    resolved = yaml.safe_load((out / "scenario.yaml").read_text())
    assert resolved["name"] == scenario.name
    if scenario.mode == "workspace":
        document = json.loads((out / "workspace.json").read_text())
        assert {"supr_capacity_center_deg", "tilt_limits_deg"} <= set(document)
        assert set(document["tilt_limits_deg"]) == {"abad", "exfl"}
        _check_headline(path.stem, document)
        return
    metrics = json.loads((out / "metrics.json").read_text())
    assert set(metrics) >= {"runs", "suppression"}
    for run in metrics["runs"]:
        table = (out / run / "trajectory.csv").read_text().splitlines()
        header = table[0].split(",")
        assert tuple(header[:7]) == TRAJECTORY_FIRST_COLUMNS
        values = np.loadtxt(out / run / "trajectory.csv", delimiter=",", skiprows=1)
        assert values.shape[0] == round(3.0 * scenario.outputs.sample_hz)
        for axis in ("abad", "exfl", "supr"):
            entry = metrics["runs"][run]["axes"][axis]
            column = header.index(f"sim_{axis}_deg")
            assert np.all(np.isfinite(values[:, column]))  # measured, always
            if entry is None:
                assert np.all(np.isnan(values[:, header.index(f"ref_{axis}_deg")]))
    assert summary["runs"].keys() == metrics["runs"].keys()
    _check_headline(path.stem, metrics)
    page = (out / "report.html").read_text()
    assert page.count("<img") == len(list((out / "figures").glob("*.png")))
    assert page.index("<h2>What this run shows</h2>") < page.index("<h2>Fidelity</h2>")


def test_same_scenario_and_seed_give_byte_identical_trajectories(tmp_path: Path) -> None:
    path = SCENARIOS_DIR / "synthetic_5hz_replay.yaml"
    scenario, folder = load_scenario(path)
    scenario = scenario.model_copy(update={"duration_s": 3.0, "outputs": scenario.outputs.
                                           model_copy(update={"figures": False})})
    for name in ("a", "b"):
        run_scenario(scenario, folder, tmp_path / name, rerun="off")
    first = (tmp_path / "a" / "unsuppressed" / "trajectory.csv").read_bytes()
    assert first == (tmp_path / "b" / "unsuppressed" / "trajectory.csv").read_bytes()
    assert (tmp_path / "a" / "metrics.json").read_bytes() == (
        tmp_path / "b" / "metrics.json").read_bytes()


def _write(tmp_path: Path, document: dict) -> Path:
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(document))
    return path


RECORDING = {"path": str(DATA / "pdkit_cloudupdrs" / "subject2458_rest_left_hand.csv"),
             "format": "pdkit"}
BAD_INPUTS = [
    ({"name": "x", "input": {"synthetic": {}}, "rig": {"physcs_hz": 500}},
     r"unknown key rig\.physcs_hz; did you mean 'physics_hz'\?"),
    ({"name": "x", "input": {"synthetic": {}}, "rig": {"physics_hz": "fast"}},
     r"rig\.physics_hz: input should be a valid number"),
    ({"name": "x", "input": {"synthetic": {}}, "duration_s": -2},
     r"duration_s: input should be greater than 0, got -2"),
    ({"name": "x", "input": {"recording": {"path": "missing.csv", "format": "pdkit"}}},
     r"input\.recording\.path: no such file 'missing\.csv'"),
    ({"name": "x", "mode": "emulate", "input": {"synthetic": {}},
      "devices": [{"plugin": "tuned-absorbr"}]},
     r"devices\[0\]: unknown device 'tuned-absorbr'"),
    ({"name": "x", "input": {"recording": {**RECORDING, "format": "xlsx"}}},
     r"input\.recording\.format: input should be 'pdkit', 'paradigma' or 'csv'"),
    ({"name": "x", "input": {"synthetic": {"frequncy_hz": 5}}},
     r"frequncy_hz.*frequency_hz"),
    ({"name": "x", "input": {"synthetic": {"frequency_hz": 30}}},
     r"frequency_hz must be within 1-12 Hz"),
    ({"name": "x", "input": {"synthetic": {}, "transforms": [{"sclae": 2}]}},
     r"transforms\[0\]"),
]


@pytest.mark.parametrize(("document", "match"), BAD_INPUTS)
def test_bad_scenarios_give_one_clear_line_and_no_output(
    tmp_path: Path, document: dict, match: str
) -> None:
    path = _write(tmp_path, document)
    out = tmp_path / "out"
    process = subprocess.run(
        [sys.executable, "-m", "rig.cli", "run", str(path), "--out", str(out), "--rerun", "off"],
        capture_output=True, text=True, cwd=tmp_path,
    )
    assert process.returncode == 2
    lines = [line for line in process.stderr.splitlines() if line.startswith("tremor-rig:")]
    assert len(lines) == 1, process.stderr
    assert "Traceback" not in process.stderr
    import re

    assert re.search(match, lines[0]), lines[0]
    assert str(path) in lines[0] or "bad.yaml" in lines[0]
    assert not out.exists()
    assert not list(tmp_path.glob(".out.*"))


def test_a_recording_too_short_is_refused(tmp_path: Path) -> None:
    source = DATA / "pdkit_cloudupdrs" / "subject2458_rest_left_hand.csv"
    short = tmp_path / "short.csv"
    short.write_text("\n".join(source.read_text().splitlines()[:100]) + "\n")
    path = _write(tmp_path, {"name": "x", "input": {"recording": {"path": "short.csv",
                                                                  "format": "pdkit"}}})
    assert main(["run", str(path), "--out", str(tmp_path / "out"), "--rerun", "off"]) == 2
    assert not (tmp_path / "out").exists()


def test_an_existing_output_folder_is_kept_without_force(tmp_path: Path) -> None:
    out = tmp_path / "out"
    out.mkdir()
    (out / "keep.txt").write_text("mine")
    path = SCENARIOS_DIR / "synthetic_5hz_replay.yaml"
    assert main(["run", str(path), "--out", str(out), "--rerun", "off"]) == 2
    assert (out / "keep.txt").read_text() == "mine"


def test_an_unreachable_pose_names_time_and_axis(tmp_path: Path) -> None:
    document = {"name": "x", "input": {"synthetic": {"frequency_hz": 5,
                                                     "amplitude_deg": [0, 40, 0]}}}
    path = _write(tmp_path, document)
    process = subprocess.run(
        [sys.executable, "-m", "rig.cli", "run", str(path), "--out", str(tmp_path / "o"),
         "--rerun", "off"], capture_output=True, text=True,
    )
    assert process.returncode == 2
    assert "wrist pose out of reach" in process.stderr
    assert "largest axis exfl" in process.stderr
    assert not (tmp_path / "o").exists()
