"""Tests of rig.rerun_recording: write a two-run recording, read it back from the file."""

from __future__ import annotations

import math
import os
import subprocess
import sys
from collections import defaultdict
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pytest
import rerun as rr
from rerun.chunk import RrdReader
from scipy.spatial.transform import Rotation

from rig import kinematics
from rig.errors import RigError
from rig.geometry import PlatformGeometry
from rig.metrics import AXES
from rig.rerun_recording import (
    RUNS,
    TIMELINE,
    RerunRecording,
    RerunRecordingError,
    ViewerError,
    metrics_markdown,
    reference_path,
    wrist_path,
)
from rig.urdf_model import URDF_DIR, write_urdf

HZ = 1000
DURATION_S = 2.0
CHUNK = 500
RECORDING_ID = "sine-seed0"
METRICS = {
    "runs": {
        "unsuppressed": {"abad": {"pearson_r": 0.9912, "lag_s": None}, "exfl": None,
                         "supr": None},
        "suppressed": {"abad": {"pearson_r": 0.5, "lag_s": 0.012}, "exfl": None,
                       "supr": None},
    },
    "suppression": {"abad": {"tremor_band_power_reduction_db": 9.54}, "exfl": None,
                    "supr": None},
}


@pytest.fixture(autouse=True, scope="module")
def _strict() -> Iterator[None]:
    """Logging mistakes raise here, instead of warning; put back for other modules."""
    before = rr.strict_mode()
    rr.set_strict_mode(True)
    yield
    rr.set_strict_mode(before)


def _motion(run: str) -> dict[str, np.ndarray]:
    """A 2 s sine on every axis at 1 kHz; the suppressed run moves a third as much."""
    t = np.arange(round(DURATION_S * HZ)) / HZ
    ref = np.stack(
        [math.radians(amplitude) * np.sin(2 * np.pi * 2.0 * t + phase)
         for amplitude, phase in ((8.0, 0.0), (10.0, 1.0), (6.0, 2.0))],
        axis=1,
    )
    sim = ref if run == "unsuppressed" else ref / 3.0
    poses = np.zeros((t.size, 6))
    poses[:, 0] = 2e-3 * np.sin(2 * np.pi * 1.0 * t)  # a little translation too
    poses[:, 3:] = sim
    angles = kinematics.inverse(PlatformGeometry(), poses).angles
    rng = np.random.default_rng(0)
    columns = {
        "ref_angles": ref,
        "sim_angles": sim,
        "servo_angles": angles,
        "motor_voltage": rng.normal(size=(t.size, 6)),
        "motor_current": rng.normal(size=(t.size, 6)),
        "servo_torque": rng.normal(size=(t.size, 6)),
        "loop_error": np.abs(rng.normal(scale=1e-5, size=t.size)),
        "platform_pose": poses,
    }
    if run == "suppressed":
        columns["device_wrench"] = rng.normal(size=(t.size, 6))
    return {"t": t, **columns}


def _write(path: Path, runs: tuple[str, ...] = RUNS) -> dict[str, dict[str, np.ndarray]]:
    motions = {run: _motion(run) for run in runs}
    with RerunRecording(path, mode="save", recording_id=RECORDING_ID, urdf_dir=URDF_DIR,
                        geometry=PlatformGeometry(), runs=runs) as recording:
        for run in runs:
            recording.log_model(run)
            motion = motions[run]
            for start in range(0, motion["t"].size, CHUNK):
                part = slice(start, start + CHUNK)
                recording.log_chunk(
                    run, motion["t"][part],
                    {name: value[part] for name, value in motion.items() if name != "t"},
                )
        recording.log_metrics(METRICS)
    return motions


@pytest.fixture(scope="module")
def written(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict]:
    path = tmp_path_factory.mktemp("rerun") / "recording.rrd"
    return path, _write(path)


@pytest.fixture(scope="module")
def entities(written: tuple[Path, dict]) -> dict[str, list[pa.RecordBatch]]:
    """The recording's record batches by entity path."""
    by_path: dict[str, list[pa.RecordBatch]] = defaultdict(list)
    for chunk in RrdReader(written[0]).stream().to_chunks():
        by_path[chunk.entity_path].append(chunk.to_record_batch())
    return dict(by_path)


def _column(batches: list[pa.RecordBatch], name: str) -> tuple[np.ndarray | None, list[Any]]:
    """Times (s, None if static) and values of a component, sorted by time."""
    times: list[float] = []
    values: list[Any] = []
    for batch in batches:
        if name not in batch.schema.names:
            continue
        values += batch.column(name).to_pylist()
        if TIMELINE in batch.schema.names:
            ns = batch.column(TIMELINE).cast(pa.int64()).to_numpy()
            times += list(ns * 1e-9)
    if not times:
        return None, values
    order = np.argsort(times, kind="stable")
    return np.asarray(times)[order], [values[i] for i in order]


def _flat(batches: list[pa.RecordBatch], name: str, width: int) -> np.ndarray:
    """A component of one instance per row as an array (rows, width), in logged order."""
    parts = [batch.column(name).flatten().flatten().to_numpy(zero_copy_only=False)
             for batch in batches if name in batch.schema.names]
    return np.concatenate(parts).reshape(-1, width) if parts else np.empty((0, width))


def _transforms(batches: list[pa.RecordBatch], child_frame: str | None = None) -> dict[str, Any]:
    """The transforms of an entity (those to ``child_frame`` only, if given), by time."""
    batches = [batch for batch in batches if "Transform3D:child_frame" in batch.schema.names]
    child = np.concatenate([batch.column("Transform3D:child_frame").flatten().to_numpy(
        zero_copy_only=False) for batch in batches])
    parent = np.concatenate([batch.column("Transform3D:parent_frame").flatten().to_numpy(
        zero_copy_only=False) for batch in batches])
    timed = all(TIMELINE in batch.schema.names for batch in batches)
    t = (np.concatenate([batch.column(TIMELINE).cast(pa.int64()).to_numpy() * 1e-9
                         for batch in batches]) if timed else None)
    rows = np.flatnonzero(child == child_frame) if child_frame else np.arange(child.size)
    if t is not None:
        rows = rows[np.argsort(t[rows], kind="stable")]
    translation = _flat(batches, "Transform3D:translation", 3)
    quaternion = _flat(batches, "Transform3D:quaternion", 4)
    return {
        "t": None if t is None else t[rows],
        "translation": translation[rows] if translation.size else translation,
        "quaternion": quaternion[rows] if quaternion.size else quaternion,
        "parent": set(parent[rows]),
        "child": set(child[rows]),
    }


# --------------------------------------------------------------------------- structure


def test_file_is_one_recording_with_the_given_ids(written: tuple[Path, dict]) -> None:
    (entry,) = RrdReader(written[0]).recordings()
    assert (entry.application_id, entry.recording_id) == ("tremor-rig", RECORDING_ID)


def test_both_runs_have_their_own_subtree(entities: dict) -> None:
    for run in RUNS:
        paths = [path for path in entities if path.startswith(f"/{run}/")]
        for part in ("wrist", "servos", "motors", "stewart_legs", "stewart_platform"):
            assert any(path.startswith(f"/{run}/{part}") for path in paths), (run, part)
    assert "/suppressed/device/force_n" in entities
    assert not any(path.startswith("/unsuppressed/device") for path in entities)


@pytest.mark.parametrize("run", RUNS)
def test_urdf_is_logged_under_each_run_with_its_own_frames(entities: dict, run: str) -> None:
    geometry = PlatformGeometry()
    for link, shape in (("rod_1", "Cylinders3D"), ("horn_6", "Cylinders3D"), ("tool", "Boxes3D")):
        robot = "stewart_platform" if link == "tool" else "stewart_legs"
        batches = entities[f"/{run}/{robot}/visual_geometries/{link}/visual_0"]
        assert any(name.startswith(shape) for batch in batches for name in batch.schema.names)
        t, frame = _column(batches, "CoordinateFrame:frame")
        assert t is None and frame == [[f"{run}/{link}"]]  # static, in the run's own frame
    _, lengths = _column(entities[f"/{run}/stewart_legs/visual_geometries/rod_1/visual_0"],
                         "Cylinders3D:lengths")
    assert lengths[0][0] == pytest.approx(geometry.rod_length, rel=1e-6)
    defaults = _transforms(entities[f"/{run}/stewart_legs/joint_transforms"])
    assert defaults["t"] is None and len(defaults["child"]) == 18
    assert all(frame.startswith(f"{run}/") for frame in defaults["child"] | defaults["parent"])
    hook = _transforms(entities[f"/{run}/stewart_legs"])
    assert (hook["parent"], hook["child"]) == ({f"tf#/{run}"}, {f"{run}/base"})
    assert not any(path.startswith("/tf_static") for path in entities)


def test_blueprint_is_stored_with_the_comparison_views(written: tuple[Path, dict]) -> None:
    reader = RrdReader(written[0])
    (blueprint,) = reader.blueprints()
    views: dict[str, dict[str, Any]] = defaultdict(dict)
    for chunk in reader.stream(store=blueprint).to_chunks():
        if not chunk.entity_path.startswith("/view/"):
            continue
        view_id = chunk.entity_path.split("/")[2]
        batch = chunk.to_record_batch()
        for name in ("ViewBlueprint:class_identifier", "ViewBlueprint:space_origin",
                     "ViewContents:query"):
            if name in batch.schema.names:
                views[view_id][name] = batch.column(name).to_pylist()[-1]
    kinds = [(view["ViewBlueprint:class_identifier"][0], view["ViewBlueprint:space_origin"][0])
             for view in views.values()]
    assert ("3D", "/unsuppressed") in kinds and ("3D", "/suppressed") in kinds
    assert ("TextDocument", "/metrics") in kinds
    queries = [sorted(view.get("ViewContents:query", [])) for view in views.values()]
    for axis in AXES:
        assert sorted([reference_path(axis)] + [wrist_path(run, axis) for run in RUNS]) in queries


def test_blueprint_shows_only_the_runs_present(tmp_path: Path) -> None:
    path = tmp_path / "one.rrd"
    with RerunRecording(path, recording_id="one", urdf_dir=URDF_DIR,
                        geometry=PlatformGeometry(), runs=("unsuppressed",)) as recording:
        recording.log_model("unsuppressed")
    reader = RrdReader(path)
    origins = []
    for chunk in reader.stream(store=reader.blueprints()[0]).to_chunks():
        batch = chunk.to_record_batch()
        if "ViewBlueprint:space_origin" in batch.schema.names:
            origins += [row[0] for row in batch.column("ViewBlueprint:space_origin").to_pylist()]
    assert "/unsuppressed" in origins
    assert not any(origin.startswith("/suppressed") for origin in origins)


def _blueprint_parts(path: Path) -> dict[str, set[str]]:
    """The ids of the views and of the containers in a file's blueprint."""
    reader = RrdReader(path)
    parts: dict[str, set[str]] = {"view": set(), "container": set()}
    for chunk in reader.stream(store=reader.blueprints()[0]).to_chunks():
        kind, _, rest = chunk.entity_path.strip("/").partition("/")
        if kind in parts:
            parts[kind].add(rest.split("/")[0])
    return parts


def test_every_recording_gives_its_views_the_same_ids(tmp_path: Path) -> None:
    """The SDK keeps every entity path part it has seen for the life of the process, and a
    view or container is logged under its id: ids of their own each recording (the SDK's
    random ones) grew a worker by every recording it wrote (issue 21)."""
    parts = []
    for name in ("a", "b"):
        with RerunRecording(tmp_path / f"{name}.rrd", recording_id=name, urdf_dir=URDF_DIR,
                            geometry=PlatformGeometry(), runs=RUNS) as recording:
            recording.log_model(RUNS[0])
        parts.append(_blueprint_parts(tmp_path / f"{name}.rrd"))
    assert parts[0] == parts[1]
    # one id a view: 2 rigs, 3 wrist axes, the metrics, 5 + 7 drive views
    assert len(parts[0]["view"]) == 18
    assert len(parts[0]["container"]) == 8


def _threads() -> int:
    """The process's threads, native ones too (the Rerun SDK's are Rust threads)."""
    return len(list(Path("/proc/self/task").iterdir()))


def _one_recording(path: Path) -> None:
    with RerunRecording(path, recording_id=path.stem, urdf_dir=URDF_DIR,
                        geometry=PlatformGeometry(), runs=("unsuppressed",)) as recording:
        recording.log_model("unsuppressed")


def test_closed_recordings_do_not_pile_up_in_the_process(tmp_path: Path) -> None:
    """The SDK keeps a closed stream, and the stream it writes the default blueprint with,
    each with two threads and its buffers, until told to drop them: recordings written one
    after another in one worker must not accumulate (tests/worker_memory_test.py measures
    the memory of a worker)."""
    _one_recording(tmp_path / "r0.rrd")
    before = _threads()
    for i in range(1, 6):
        _one_recording(tmp_path / f"r{i}.rrd")
    assert _threads() == before  # 4 a recording when both were kept, 2 with the blueprint's
    for i in range(6):  # each file is whole, with its blueprint: it opens as a store
        reader = RrdReader(tmp_path / f"r{i}.rrd")
        assert reader.stream().collect() is not None
        assert len(reader.blueprints()) == 1


def test_rerun_off_in_the_environment_writes_no_file(tmp_path: Path) -> None:
    """``RERUN=off`` disables the SDK: no file, as the SDK's own ``save`` does."""
    program = (
        "import sys\n"
        "from pathlib import Path\n"
        "from rig.geometry import PlatformGeometry\n"
        "from rig.rerun_recording import RerunRecording\n"
        "from rig.urdf_model import URDF_DIR\n"
        "with RerunRecording(Path(sys.argv[1]), recording_id='off', urdf_dir=URDF_DIR,\n"
        "                    geometry=PlatformGeometry(), runs=('unsuppressed',)) as r:\n"
        "    r.log_model('unsuppressed')\n"
    )
    root = Path(__file__).resolve().parents[1]
    environment = {**os.environ, "RERUN": "off", "PYTHONPATH": os.pathsep.join(
        [str(root), os.environ.get("PYTHONPATH", "")])}
    done = subprocess.run([sys.executable, "-c", program, str(tmp_path / "off.rrd")],
                          cwd=root, env=environment, capture_output=True, text=True,
                          timeout=120, check=False)
    assert done.returncode == 0, done.stderr
    assert not (tmp_path / "off.rrd").exists()


def test_a_scripts_own_global_recording_is_left_alone(tmp_path: Path) -> None:
    rr.init("a-users-script", recording_id="theirs")
    try:
        _one_recording(tmp_path / "r.rrd")
        global_recording = rr.get_global_data_recording()
        assert global_recording is not None
        assert global_recording.get_recording_id() == "theirs"
    finally:
        rr.init("a-users-script", init_logging=False)  # drop it again for the other tests
    assert rr.get_global_data_recording() is None


# --------------------------------------------------------------------------- series


@pytest.mark.parametrize("run", RUNS)
@pytest.mark.parametrize("k", range(3))
def test_wrist_angles_read_back_equal_in_degrees(
    entities: dict, written: tuple[Path, dict], run: str, k: int
) -> None:
    motion = written[1][run]
    t, values = _column(entities[wrist_path(run, AXES[k])], "Scalars:scalars")
    assert t is not None and len(values) == motion["t"].size
    np.testing.assert_allclose(t, motion["t"], atol=1e-9)
    expected = np.degrees(motion["sim_angles"][:, k])
    np.testing.assert_allclose([row[0] for row in values], expected, rtol=1e-6, atol=1e-6)


@pytest.mark.parametrize("k", range(3))
def test_reference_is_logged_once_at_a_shared_path(
    entities: dict, written: tuple[Path, dict], k: int
) -> None:
    motion = written[1]["unsuppressed"]
    _, values = _column(entities[reference_path(AXES[k])], "Scalars:scalars")
    assert len(values) == motion["t"].size  # not once per run
    np.testing.assert_allclose([row[0] for row in values], np.degrees(motion["ref_angles"][:, k]),
                               rtol=1e-6, atol=1e-6)


def test_multi_series_keep_their_units(entities: dict, written: tuple[Path, dict]) -> None:
    motion = written[1]["suppressed"]
    _, angles = _column(entities["/suppressed/servos/angle_deg"], "Scalars:scalars")
    np.testing.assert_allclose(angles, np.degrees(motion["servo_angles"]), rtol=1e-6, atol=1e-6)
    _, error = _column(entities["/suppressed/loop_error_mm"], "Scalars:scalars")
    np.testing.assert_allclose([row[0] for row in error], motion["loop_error"] * 1e3, rtol=1e-6)
    _, torque = _column(entities["/suppressed/device/torque_nm"], "Scalars:scalars")
    np.testing.assert_allclose(torque, motion["device_wrench"][:, 3:], rtol=1e-6)
    _, names = _column(entities["/suppressed/servos/angle_deg"], "SeriesLines:names")
    assert names == [[f"servo_{leg}" for leg in range(1, 7)]]


# --------------------------------------------------------------------------- motion


def _apply(translation: np.ndarray, quaternion: np.ndarray, point: np.ndarray) -> np.ndarray:
    return translation + Rotation.from_quat(quaternion).apply(point)


@pytest.mark.parametrize("run", RUNS)
def test_rods_logged_reach_their_platform_anchors(
    entities: dict, written: tuple[Path, dict], run: str
) -> None:
    """Compose base -> horn -> rod as logged: the rod's far end is the platform anchor."""
    geometry = PlatformGeometry()
    motion = written[1][run]
    rows = np.arange(0, motion["t"].size, 97)
    anchors = kinematics.platform_points(geometry, motion["platform_pose"][rows])
    home_tips = kinematics.horn_tips(geometry, np.zeros((1, 6)))[0]
    home_rods = kinematics.platform_points(geometry, np.zeros((1, 6)))[0] - home_tips
    for i in range(6):
        horn = _transforms(entities[f"/{run}/joint_motion"], f"{run}/horn_{i + 1}")
        ball = _transforms(entities[f"/{run}/joint_motion"], f"{run}/rod_{i + 1}")
        assert (horn["parent"], horn["child"]) == ({f"{run}/base"}, {f"{run}/horn_{i + 1}"})
        assert (ball["parent"], ball["child"]) == ({f"{run}/horn_{i + 1}"}, {f"{run}/rod_{i + 1}"})
        for j, row in enumerate(rows):
            in_horn = _apply(ball["translation"][row], ball["quaternion"][row], home_rods[i])
            end = _apply(horn["translation"][row], horn["quaternion"][row], in_horn)
            np.testing.assert_allclose(end, anchors[j, i], atol=3e-6)  # float32 of 0.2 m


def test_horns_turn_as_rerun_turns_the_urdf_joint(
    entities: dict, written: tuple[Path, dict]
) -> None:
    tree = rr.urdf.UrdfTree.from_file_path(URDF_DIR / "stewart.urdf", frame_prefix="suppressed/")
    motion = written[1]["suppressed"]
    horn = _transforms(entities["/suppressed/joint_motion"], "suppressed/horn_3")
    for row in (0, 333, 1500):
        own = tree.get_joint_by_name("servo_3").compute_transform(motion["servo_angles"][row, 2])
        quaternion = np.asarray(own.quaternion.as_arrow_array().to_pylist()[0])
        translation = np.asarray(own.translation.as_arrow_array().to_pylist()[0])
        np.testing.assert_allclose(horn["quaternion"][row], quaternion, atol=1e-6)
        np.testing.assert_allclose(horn["translation"][row], translation, atol=1e-7)


def test_platform_takes_its_pose(entities: dict, written: tuple[Path, dict]) -> None:
    geometry = PlatformGeometry()
    poses = written[1]["unsuppressed"]["platform_pose"]
    platform = _transforms(entities["/unsuppressed/joint_motion"], "unsuppressed/platform")
    assert (platform["parent"], platform["child"]) == ({"unsuppressed/base"},
                                                       {"unsuppressed/platform"})
    np.testing.assert_allclose(platform["translation"],
                               poses[:, :3] + [0.0, 0.0, geometry.home_height], atol=1e-7)
    expected = kinematics.rotation_matrices(poses[:, 3], poses[:, 4], poses[:, 5])
    np.testing.assert_allclose(Rotation.from_quat(platform["quaternion"]).as_matrix(), expected,
                               atol=1e-6)


# --------------------------------------------------------------------------- metrics


def test_metrics_are_a_static_markdown_document(entities: dict) -> None:
    t, text = _column(entities["/metrics"], "TextDocument:text")
    assert t is None
    assert "| pearson_r | 0.9912 |" in text[-1][0]
    assert "| tremor_band_power_reduction_db | 9.54 |" in text[-1][0]


def test_metrics_markdown_tables() -> None:
    text = metrics_markdown(METRICS)
    assert "## run: unsuppressed" in text and "## run: suppressed" in text
    assert "| metric | abad |" in text and "| lag_s | - |" in text
    assert "not evaluated: exfl, supr" in text
    assert "| seed | 3 |" in metrics_markdown({"settings": {"seed": 3}})


# --------------------------------------------------------------------------- the file


def test_rerun_cli_verifies_the_file(written: tuple[Path, dict]) -> None:
    result = subprocess.run(
        [sys.executable, "-m", "rerun", "rrd", "verify", str(written[0])],
        capture_output=True, text=True, timeout=120, check=False,
    )
    assert result.returncode == 0, result.stdout + result.stderr
    assert "verified without error" in result.stdout + result.stderr


# --------------------------------------------------------------------------- errors


def test_spawn_without_a_viewer_says_so(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.setenv("PATH", str(tmp_path))  # no `rerun` executable anywhere
    with pytest.raises(ViewerError, match=r"^mode 'spawn': no Rerun viewer") as error:
        RerunRecording(None, mode="spawn", recording_id="x", urdf_dir=URDF_DIR,
                       geometry=PlatformGeometry(), runs=RUNS)
    assert isinstance(error.value, RigError) and "\n" not in str(error.value)


def _viewer_on_path(monkeypatch: pytest.MonkeyPatch, display: bool = True) -> None:
    """Pretend a viewer is installed (nothing is started) and a display is, or is not, set."""
    monkeypatch.setattr("shutil.which", lambda name: "/usr/bin/rerun")
    for name in ("DISPLAY", "WAYLAND_DISPLAY", "WAYLAND_SOCKET"):
        monkeypatch.delenv(name, raising=False)
    if display:
        monkeypatch.setenv("DISPLAY", ":0")


def _raise(message: str) -> Any:
    def fail(self: rr.RecordingStream, **_: Any) -> None:
        raise RuntimeError(message)

    return fail


@pytest.mark.skipif(sys.platform in ("darwin", "win32"), reason="needs no DISPLAY there")
def test_spawn_without_a_display_says_so(monkeypatch: pytest.MonkeyPatch) -> None:
    _viewer_on_path(monkeypatch, display=False)
    monkeypatch.setattr(rr.RecordingStream, "spawn", _raise("must not be called"))
    with pytest.raises(ViewerError, match="no display for the Rerun viewer"):
        RerunRecording(None, mode="spawn", recording_id="x", urdf_dir=URDF_DIR,
                       geometry=PlatformGeometry(), runs=RUNS)


def test_spawn_that_fails_to_start_says_so(monkeypatch: pytest.MonkeyPatch) -> None:
    _viewer_on_path(monkeypatch)
    monkeypatch.setattr(rr.RecordingStream, "spawn",
                        _raise("Failed to find Rerun Viewer executable in PATH.\n\n    more"))
    with pytest.raises(ViewerError, match="did not start: Failed to find") as error:
        RerunRecording(None, mode="spawn", recording_id="x", urdf_dir=URDF_DIR,
                       geometry=PlatformGeometry(), runs=RUNS)
    assert "\n" not in str(error.value)


def test_a_viewer_that_went_away_is_reported_at_close(monkeypatch: pytest.MonkeyPatch) -> None:
    _viewer_on_path(monkeypatch)
    monkeypatch.setattr(rr.RecordingStream, "spawn", lambda self, **_: None)
    recording = RerunRecording(None, mode="spawn", recording_id="x", urdf_dir=URDF_DIR,
                               geometry=PlatformGeometry(), runs=RUNS)
    monkeypatch.setattr(rr.RecordingStream, "flush",
                        _raise("gRPC has been unable to connect for 6s, uri: ...\nmore"))
    with pytest.raises(ViewerError, match="did not take the recording: gRPC has been unable"):
        recording.close()


def _open(tmp_path: Path, **changes: Any) -> RerunRecording:
    arguments: dict[str, Any] = {"path": tmp_path / "x.rrd", "mode": "save",
                                 "recording_id": "x", "urdf_dir": URDF_DIR,
                                 "geometry": PlatformGeometry(), "runs": RUNS}
    arguments.update(changes)
    return RerunRecording(arguments.pop("path"), **arguments)


@pytest.mark.parametrize(
    ("changes", "match"),
    [
        ({"mode": "show"}, "mode must be 'save' or 'spawn', got 'show'"),
        ({"path": None}, "mode 'save' needs a path"),
        ({"mode": "spawn"}, "mode 'spawn' streams to a viewer and writes no file"),
        ({"runs": ()}, "runs must name at least one run"),
        ({"runs": ("a/b",)}, "'a/b' is not a valid run name"),
        ({"runs": ("x", "x")}, "runs must be distinct"),
        ({"geometry": PlatformGeometry(rod_length=0.2)}, "not written from this geometry"),
        ({"urdf_dir": Path("/nonexistent")}, "urdf_dir: no stewart.urdf"),
    ],
)
def test_construction_errors(tmp_path: Path, changes: dict, match: str) -> None:
    with pytest.raises(RerunRecordingError, match=match):
        _open(tmp_path, **changes)


def test_urdf_written_for_another_geometry_is_accepted_with_it(tmp_path: Path) -> None:
    geometry = PlatformGeometry(rod_length=0.2)
    write_urdf(geometry, tmp_path / "urdf")
    with _open(tmp_path, geometry=geometry, urdf_dir=tmp_path / "urdf") as recording:
        recording.log_model("suppressed")
    paths = {chunk.entity_path for chunk in RrdReader(tmp_path / "x.rrd").stream().to_chunks()}
    assert "/suppressed/stewart_legs" in paths
    assert any(path.startswith("/suppressed/stewart_platform") for path in paths)
    assert not any(path.startswith("/unsuppressed/") for path in paths)  # logged once


def _chunk(n: int = 4, **changes: Any) -> dict[str, Any]:
    columns: dict[str, Any] = {"sim_angles": np.zeros((n, 3)), "servo_angles": np.zeros((n, 6)),
                               "platform_pose": np.zeros((n, 6))}
    columns.update(changes)
    return {name: value for name, value in columns.items() if value is not None}


@pytest.mark.parametrize(
    ("run", "t", "columns", "match"),
    [
        ("both", np.arange(4.0), _chunk(), r"run must be one of \['unsuppressed', 'suppressed'\]"),
        ("suppressed", np.zeros((4, 1)), _chunk(), r"t must have shape \(n,\)"),
        ("suppressed", np.array([0.0, np.nan, 2.0, 3.0]), _chunk(), "t must be finite"),
        ("suppressed", np.arange(4.0), _chunk(sim_angle=np.zeros((4, 3))),
         "unknown column 'sim_angle' \\(did you mean 'sim_angles'\\?\\)"),
        ("suppressed", np.arange(4.0), _chunk(servo_angles=np.zeros((4, 3))),
         r"servo_angles must have shape \(4, 6\) \(n = len\(t\)\), got \(4, 3\)"),
        ("suppressed", np.arange(4.0), _chunk(loop_error=np.zeros((5,))),
         r"loop_error must have shape \(4,\)"),
        ("suppressed", np.arange(4.0), _chunk(servo_angles=None),
         "platform_pose needs servo_angles"),
    ],
)
def test_chunk_errors(
    tmp_path: Path, run: str, t: np.ndarray, columns: Mapping[str, Any], match: str
) -> None:
    with _open(tmp_path) as recording, pytest.raises(RerunRecordingError, match=match):
        recording.log_chunk(run, t, columns)


def test_a_closed_recording_refuses_more(tmp_path: Path) -> None:
    recording = _open(tmp_path)
    recording.close()
    recording.close()  # idempotent
    with pytest.raises(RerunRecordingError, match="closed"):
        recording.log_chunk("suppressed", np.arange(4.0), _chunk())
