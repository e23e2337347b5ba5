"""Rerun recordings that compare suppressed and unsuppressed motion (issue 8).

Every Rerun call of tremor-rig lives here. One recording holds every run of a scenario as a
sibling subtree (``/unsuppressed``, ``/suppressed``), so one viewer shows them side by side
under one blueprint, which is stored in the file.

Entity paths (RUN is a run name, AXIS one of abad, exfl, supr):

=====================================  =====================================================
``/reference/wrist/AXIS_deg``          the wrist motion asked for (logged once, shared)
``/RUN/wrist/AXIS_deg``                the wrist motion measured from the simulated platform
``/RUN/servos/angle_deg``              six series ``servo_1`` ... ``servo_6``
``/RUN/servos/torque_nm``              six series
``/RUN/motors/voltage_v``              six series
``/RUN/motors/current_a``              six series
``/RUN/device/force_n``                ``fx, fy, fz`` of the device wrench
``/RUN/device/torque_nm``              ``tx, ty, tz`` of the device wrench
``/RUN/loop_error_mm``                 largest loop-closure error over the six legs
``/RUN/stewart_legs/...``              the legs' URDF (static)
``/RUN/stewart_platform/...``          the platform's URDF (static)
``/RUN/joint_motion``                  the motion: 13 transforms a step (six horns, six
                                       rods, the platform)
``/metrics``                           the run's metrics and suppression, markdown
=====================================  =====================================================

The model is the rig's URDF loaded with `rerun.urdf.UrdfTree`, per run, with the frame
prefix ``RUN/`` so the runs' transform frames stay apart. Rerun 0.41 connects the links by
named transform frames (``RUN/base``, ``RUN/horn_1``, ...); the legs' base frame is hung
below the run's entity frame ``tf#/RUN`` so a 3D view rooted at ``/RUN`` sees it. The
motion is logged as columns of `Transform3D` between those frames: each horn turns about
its servo axis; each rod turns from its home direction to the line from its horn tip M_i
to its platform anchor P_i (rig.kinematics, paper eqs 2 and 6), the shortest turn, since a
spherical joint's own angles are not recorded and a rod's spin about its axis does not
show; the platform takes its pose. The URDF's default transforms stay as the static pose
the motion overrides.
"""

from __future__ import annotations

import difflib
import math
import os
import shutil
import sys
import uuid
from collections.abc import Mapping, Sequence
from pathlib import Path
from types import TracebackType
from typing import Any, Literal

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from rig import kinematics
from rig.errors import RigError
from rig.geometry import PlatformGeometry
from rig.metrics import AXES
from rig.urdf_model import LEG_FILE, PLATFORM_FILE

__all__ = [
    "COLUMNS",
    "RUNS",
    "TIMELINE",
    "RerunRecording",
    "RerunRecordingError",
    "ViewerError",
    "metrics_markdown",
    "reference_path",
    "wrist_path",
]

RUNS: tuple[str, str] = ("unsuppressed", "suppressed")
"""The run names, in the order the blueprint shows them."""

TIMELINE = "sim_time"
"""The one timeline: simulated time, a duration in seconds."""

COLUMNS: dict[str, int | tuple[int, ...]] = {
    "ref_angles": 3,
    "sim_angles": 3,
    "servo_angles": 6,
    "motor_voltage": 6,
    "motor_current": 6,
    "servo_torque": 6,
    "device_wrench": 6,
    "loop_error": (),
    "platform_pose": 6,
}
"""The columns `RerunRecording.log_chunk` takes, with the width of one row (SI units)."""

_RAD_TO_DEG = 180.0 / math.pi
_M_TO_MM = 1000.0
_URDF_TOLERANCE = 1e-6  # m: the URDF must have been written from the recording's geometry
_SPAWN_FLUSH_S = 30.0  # a viewer that has not taken the data by then is gone
_DISPLAY_VARIABLES = ("DISPLAY", "WAYLAND_DISPLAY", "WAYLAND_SOCKET")
_SERVOS = tuple(f"servo_{leg}" for leg in range(1, 7))
_JOINTS = 13  # moving joints: six servos, six rods' ball joints, the free platform
_RUN_COLOURS = {"reference": (150, 150, 150), "unsuppressed": (230, 85, 50),
                "suppressed": (30, 120, 220)}
_SPARE_COLOURS = ((40, 160, 90), (160, 80, 200), (200, 160, 30))
_AXIS_TITLES = {"abad": "abad: abduction / adduction (deg)",
                "exfl": "exfl: extension / flexion (deg)",
                "supr": "supr: supination / pronation (deg)"}
# (column, entity below /RUN, series names, scale to the unit in the path, view title)
_SERIES: tuple[tuple[str, str, tuple[str, ...], float, str], ...] = (
    ("servo_angles", "servos/angle_deg", _SERVOS, _RAD_TO_DEG, "servo angle (deg)"),
    ("servo_torque", "servos/torque_nm", _SERVOS, 1.0, "servo torque (N m)"),
    ("motor_voltage", "motors/voltage_v", _SERVOS, 1.0, "motor voltage (V)"),
    ("motor_current", "motors/current_a", _SERVOS, 1.0, "motor current (A)"),
    ("loop_error", "loop_error_mm", ("loop error",), _M_TO_MM, "loop error (mm)"),
)
# (entity below /RUN, series names, part of the wrench, view title)
_DEVICE = (("device/force_n", ("fx", "fy", "fz"), slice(0, 3), "device force (N)"),
           ("device/torque_nm", ("tx", "ty", "tz"), slice(3, 6), "device torque (N m)"))
# a three-quarter view of the rig from the front right, looking at the mid-rods
_EYE_POSITION = (0.32, -0.40, 0.32)
_EYE_TARGET = (0.0, 0.0, 0.19)
# the namespace of the blueprint's view and container ids (uuid5 of their place in it)
_BLUEPRINT_IDS = uuid.UUID("6d0f4b1e-54a7-4d6c-9d43-2a1f0c5e7b38")


def _drop_closed_streams() -> None:
    """Have the Rerun SDK free the recording streams that nothing holds any more.

    The SDK keeps every `rr.RecordingStream` made in Python, disconnected, with its two
    threads and buffers, until ``rr.init`` (or the end of the process) drops the ones no one
    holds: measured 0.3-0.9 MB and two threads a recording, so a worker that runs job after
    job grew by every recording it wrote (issue 21). ``rr.init(..., init_logging=False)``
    drops them without making a recording. It also flushes the streams still held and
    clears the global recording, so it is skipped while the process has one (a script that
    called ``rr.init`` itself keeps its recording).
    """
    if rr.get_global_data_recording() is None:
        rr.init("tremor-rig", init_logging=False)


def _save_with_default_blueprint(
    rec: rr.RecordingStream, path: Path, application_id: str, blueprint: rrb.Blueprint
) -> None:
    """``rec.save(path, default_blueprint=blueprint)``, without leaking the blueprint's stream.

    rerun-sdk 0.41's ``save`` logs the blueprint into a stream of its own that writes to a
    memory sink, and that sink's storage holds the stream it belongs to (to flush it when
    read): a reference cycle, so the stream, its two threads and its buffers stay for the
    life of the process, about 0.7 MB a recording (issue 21). Here the blueprint's stream is
    made the way the SDK makes it (``rerun.blueprint.api.create_in_memory_blueprint``), but
    kept, and disconnected once its messages are in the file: that drops the memory sink
    and with it the cycle, and `_drop_closed_streams` then frees the stream. Private names
    of the SDK (``RecordingStream._from_native``, ``Blueprint._log_to_stream``): pinned to
    rerun-sdk 0.41 in pyproject.toml, and tests/rerun_recording_test.py fails on a change.
    """
    if not rec.is_enabled():  # RERUN=off: the SDK's own warning, and no file, as before
        rec.save(path)
        return
    bindings = rr.bindings
    stream = rr.RecordingStream._from_native(bindings.new_blueprint(
        application_id=application_id, make_default=False, make_thread_default=False,
        default_enabled=True))
    try:
        stream.set_time("blueprint", sequence=0)
        blueprint._log_to_stream(stream)
        storage = stream.memory_recording().storage
        bindings.save(path=str(path), default_blueprint=storage, recording=rec.to_native(),
                      write_footer=True)
    finally:
        stream.disconnect()  # the memory sink goes: nothing holds the stream any more


class RerunRecordingError(RigError, ValueError):
    """A recording asked for something it cannot log (names the argument or column)."""


class ViewerError(RigError, RuntimeError):
    """Mode ``spawn`` without a Rerun viewer that can start, or one that went away."""


def reference_path(axis: str) -> str:
    """Entity path of the reference wrist angle of one axis, deg."""
    return f"/reference/wrist/{axis}_deg"


def wrist_path(run: str, axis: str) -> str:
    """Entity path of a run's simulated wrist angle of one axis, deg."""
    return f"/{run}/wrist/{axis}_deg"


# --------------------------------------------------------------------------- quaternions
# All quaternions are [x, y, z, w] (Rerun's order), arrays shaped (..., 4).


def _quaternion_product(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """p q: the turn q followed by the turn p."""
    pv, pw = p[..., :3], p[..., 3:]
    qv, qw = q[..., :3], q[..., 3:]
    vector = pw * qv + qw * pv + np.cross(pv, qv)
    scalar = pw * qw - np.sum(pv * qv, axis=-1, keepdims=True)
    return np.concatenate([vector, scalar], axis=-1)


def _conjugate(q: np.ndarray) -> np.ndarray:
    return np.concatenate([-q[..., :3], q[..., 3:]], axis=-1)


def _axis_angle(axes: np.ndarray, angles: np.ndarray) -> np.ndarray:
    """Turns by ``angles`` (N, K) about unit ``axes`` (K, 3), (N, K, 4)."""
    half = 0.5 * angles[..., None]
    return np.concatenate([np.sin(half) * axes, np.cos(half)], axis=-1)


def _shortest_turn(start: np.ndarray, end: np.ndarray) -> np.ndarray:
    """The smallest turn that takes unit vectors ``start`` onto unit vectors ``end``.

    Undefined for opposite vectors only, which a rod cannot reach (it would pass through
    its horn).
    """
    start = np.broadcast_to(start, end.shape)
    q = np.concatenate(
        [np.cross(start, end), 1.0 + np.sum(start * end, axis=-1, keepdims=True)], axis=-1
    )
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def _euler_quaternions(phi: np.ndarray, theta: np.ndarray, psi: np.ndarray) -> np.ndarray:
    """The quaternions of R = Rz(psi) Ry(theta) Rx(phi), (N, 4). Paper eq. 1."""
    cx, sx = np.cos(0.5 * phi), np.sin(0.5 * phi)
    cy, sy = np.cos(0.5 * theta), np.sin(0.5 * theta)
    cz, sz = np.cos(0.5 * psi), np.sin(0.5 * psi)
    return np.stack(
        [
            sx * cy * cz - cx * sy * sz,
            cx * sy * cz + sx * cy * sz,
            cx * cy * sz - sx * sy * cz,
            cx * cy * cz + sx * sy * sz,
        ],
        axis=-1,
    )


# --------------------------------------------------------------------------- the model


class _RunModel:
    """One run's copy of the rig's URDF: its trees, frames and entity paths."""

    def __init__(self, run: str, urdf_dir: Path, geometry: PlatformGeometry) -> None:
        self.run = run
        prefix = f"{run}/"
        self.legs = self._tree(urdf_dir / LEG_FILE, run, prefix)
        self.platform = self._tree(urdf_dir / PLATFORM_FILE, run, prefix)
        self.legs_path = f"/{run}/{self.legs.name}"
        self.platform_path = f"/{run}/{self.platform.name}"
        base = prefix + self.legs.root_link().name
        self.base_frame = base
        self.platform_frame = prefix + self.platform.root_link().name
        self.horn_frames: list[str] = []
        self.rod_frames: list[str] = []
        home_tips = kinematics.horn_tips(geometry, np.zeros((1, 6)))[0]
        home_rods = kinematics.platform_points(geometry, np.zeros((1, 6)))[0] - home_tips
        for i, servo_name in enumerate(_SERVOS):
            servo = self._joint(self.legs, servo_name, urdf_dir / LEG_FILE)
            ball = self._joint(self.legs, f"ball_{i + 1}", urdf_dir / LEG_FILE)
            _check_close(servo.origin_xyz, geometry.base_anchors[i], servo_name, urdf_dir)
            _check_close(servo.axis, geometry.servo_axes[i], f"{servo_name} axis", urdf_dir)
            _check_close(np.add(servo.origin_xyz, ball.origin_xyz), home_tips[i],
                         ball.name, urdf_dir)
            rod_end = self._joint(self.legs, f"rod_end_joint_{i + 1}", urdf_dir / LEG_FILE)
            _check_close(rod_end.origin_xyz, home_rods[i], rod_end.name, urdf_dir)
            self.horn_frames.append(prefix + servo.child_link)
            self.rod_frames.append(prefix + ball.child_link)
            if servo.parent_link != self.legs.root_link().name:
                raise RerunRecordingError(
                    f"{urdf_dir / LEG_FILE}: {servo_name} must hang from the base link, "
                    f"got {servo.parent_link}"
                )
        # the moving joints, in the order of the rows of each step of the motion
        self.motion_path = f"/{run}/joint_motion"
        self.parent_frames = [base] * 6 + self.horn_frames + [base]
        self.child_frames = self.horn_frames + self.rod_frames + [self.platform_frame]
        for i in range(6):
            name = f"platform_anchor_joint_{i + 1}"
            anchor = self._joint(self.platform, name, urdf_dir / PLATFORM_FILE)
            _check_close(anchor.origin_xyz, geometry.platform_anchors[i], name, urdf_dir)

    @staticmethod
    def _tree(path: Path, run: str, prefix: str) -> rr.urdf.UrdfTree:
        if not path.is_file():
            raise RerunRecordingError(f"urdf_dir: no {path.name} in {path.parent}")
        # entity_path_prefix is one path part (Rerun 0.41 escapes a '/' in it); the static
        # transforms go beside the model, not to the shared default /tf_static.
        probe = rr.urdf.UrdfTree.from_file_path(path)
        return rr.urdf.UrdfTree.from_file_path(
            path,
            entity_path_prefix=run,
            frame_prefix=prefix,
            static_transform_entity_path=f"/{run}/{probe.name}/joint_transforms",
        )

    @staticmethod
    def _joint(tree: rr.urdf.UrdfTree, name: str, path: Path) -> rr.urdf.UrdfJoint:
        joint = tree.get_joint_by_name(name)
        if joint is None:
            raise RerunRecordingError(f"{path}: no joint {name}")
        return joint


def _check_close(value: Sequence[float], expected: np.ndarray, what: str, urdf_dir: Path) -> None:
    """Raise unless a URDF vector (m, or a unit axis) is the geometry's, to 1e-6."""
    gap = float(np.max(np.abs(np.asarray(value, dtype=float) - expected)))
    if gap > _URDF_TOLERANCE:
        raise RerunRecordingError(
            f"urdf_dir {urdf_dir} was not written from this geometry: {what} differs by "
            f"{gap:.3g}; write it with rig.urdf_model.write_urdf(geometry, folder)"
        )


# --------------------------------------------------------------------------- metrics text


def _number(value: Any) -> str:
    if value is None:
        return "-"
    if isinstance(value, bool) or not isinstance(value, int | float):
        return str(value)
    if isinstance(value, int):
        return str(value)
    if not math.isfinite(value):
        return str(value)
    return f"{value:.4g}"


def _axes_table(per_axis: Mapping[str, Any]) -> list[str]:
    """A markdown table: one row per metric, one column per axis present."""
    axes = [axis for axis in per_axis if isinstance(per_axis[axis], Mapping)]
    names: list[str] = []
    for axis in axes:
        names += [name for name in per_axis[axis] if name not in names]
    lines = ["| metric | " + " | ".join(axes) + " |", "|---" * (len(axes) + 1) + "|"]
    for name in names:
        cells = [_number(per_axis[axis].get(name)) for axis in axes]
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    missing = [axis for axis in per_axis if per_axis[axis] is None]
    if missing:
        lines += ["", "not evaluated: " + ", ".join(missing)]
    return lines


def _is_per_axis(value: Any) -> bool:
    return (
        isinstance(value, Mapping)
        and bool(value)
        and all(key in AXES for key in value)
        and all(entry is None or isinstance(entry, Mapping) for entry in value.values())
    )


def _section(title: str, value: Any, depth: int) -> list[str]:
    heading = "#" * min(depth, 6) + f" {title}"
    if _is_per_axis(value):
        return [heading, "", *_axes_table(value), ""]
    if isinstance(value, Mapping):
        leaves = {key: entry for key, entry in value.items() if not isinstance(entry, Mapping)}
        lines = [heading, ""]
        if leaves:
            lines += ["| name | value |", "|---|---|"]
            lines += [f"| {key} | {_number(entry)} |" for key, entry in leaves.items()]
            lines.append("")
        for key, entry in value.items():
            if isinstance(entry, Mapping):
                lines += _section(str(key), entry, depth + 1)
        return lines
    return [heading, "", _number(value), ""]


def metrics_markdown(metrics: Mapping[str, Any]) -> str:
    """The metrics (metrics.json's shape) as markdown: a table per run and for suppression.

    A mapping ``{axis: {name: value} | None}`` becomes one table with a column per axis;
    any other mapping becomes a name/value table and a section per nested mapping.
    """
    lines = ["# Metrics", ""]
    runs = metrics.get("runs")
    if isinstance(runs, Mapping):
        for run, per_axis in runs.items():
            lines += _section(f"run: {run}", per_axis, 2)
    for key, value in metrics.items():
        if key == "runs" and isinstance(runs, Mapping):
            continue
        lines += _section(str(key), value, 2)
    return "\n".join(lines).rstrip() + "\n"


# --------------------------------------------------------------------------- blueprint


def _run_colour(run: str, index: int) -> tuple[int, int, int]:
    return _RUN_COLOURS.get(run, _SPARE_COLOURS[index % len(_SPARE_COLOURS)])


def _drive_views(run: str) -> list[rrb.View]:
    views: list[rrb.View] = [
        rrb.TimeSeriesView(origin=f"/{run}/{entity}", name=title)
        for _, entity, _, _, title in _SERIES
    ]
    if run != "unsuppressed":  # the run without devices
        views += [rrb.TimeSeriesView(origin=f"/{run}/{entity}", name=title)
                  for entity, _, _, title in _DEVICE]
    return views


def _blueprint(models: Sequence[_RunModel]) -> rrb.Blueprint:
    runs = [model.run for model in models]
    rigs = [
        rrb.Spatial3DView(
            origin=f"/{model.run}",
            contents=[f"{model.legs_path}/**", f"{model.platform_path}/**",
                      model.motion_path],
            name=f"{model.run}: rig",
            eye_controls=rrb.EyeControls3D(
                position=_EYE_POSITION, look_target=_EYE_TARGET, eye_up=(0.0, 0.0, 1.0)
            ),
        )
        for model in models
    ]
    wrist = [
        rrb.TimeSeriesView(
            origin="/",
            contents=[reference_path(axis)] + [wrist_path(run, axis) for run in runs],
            name=_AXIS_TITLES[axis],
        )
        for axis in AXES
    ]
    drives = rrb.Tabs(*[rrb.Grid(*_drive_views(run), name=f"{run}: drives") for run in runs])
    root = rrb.Horizontal(
        rrb.Vertical(rrb.Horizontal(*rigs), rrb.Horizontal(*wrist), row_shares=[3, 2]),
        rrb.Vertical(
            rrb.TextDocumentView(origin="/metrics", name="metrics"), drives,
            row_shares=[1, 2],
        ),
        column_shares=[3, 2],
    )
    _number_parts(root, "0")
    return rrb.Blueprint(
        root,
        rrb.BlueprintPanel(state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
        rrb.TimePanel(state="expanded"),
    )


def _number_parts(part: rrb.Container | rrb.View, place: str) -> None:
    """Give a view or container, and all it holds, ids made from their place in the tree.

    rerun-sdk 0.41 gives each a random ``uuid4``, logged as the entity path
    ``view/ID`` or ``container/ID`` of the blueprint, and the SDK keeps every entity path
    part it has seen in an interner that it never frees (``re_string_interner``, used by
    ``EntityPathPart``): measured 11 kB more native memory for each recording written,
    for the life of a worker (issue 21). With the same ids in every recording the
    interner holds them once. Ids stay distinct within a blueprint (one place, one id).
    """
    part.id = uuid.uuid5(_BLUEPRINT_IDS, f"{place} {part.name}")
    if isinstance(part, rrb.Container):
        for index, child in enumerate(part.contents):
            _number_parts(child, f"{place}.{index}")


# --------------------------------------------------------------------------- recording


def _first_line(error: BaseException) -> str:
    lines = str(error).strip().splitlines()
    return lines[0] if lines else type(error).__name__


class RerunRecording:
    """A Rerun recording of the runs of one scenario, a subtree per run.

    Parameters
    ----------
    path
        Where mode ``"save"`` writes the ``.rrd``; must be None for mode ``"spawn"``.
    mode
        ``"save"``: write ``path``, with the blueprint stored in it as the default.
        ``"spawn"``: stream to a new Rerun viewer (the ``rerun`` executable on PATH).
    application_id
        Rerun application id; recordings of one application share a blueprint.
    recording_id
        Rerun recording id, chosen by the caller so that a scenario and seed always give
        the same id (e.g. ``f"{scenario_name}-seed{seed}"``).
    urdf_dir
        Folder of the rig's ``stewart.urdf`` and ``stewart_platform.urdf``, written from
        ``geometry`` (`rig.urdf_model.write_urdf`); checked against it.
    geometry
        The rig's geometry: the rods' motion is computed from it.
    runs
        The runs this recording will hold (e.g. `RUNS`, or ``("unsuppressed",)``); the
        blueprint shows these. The first one carries the shared reference.

    Raises
    ------
    RerunRecordingError
        A wrong mode, path, run name, or a URDF that does not match ``geometry``.
    ViewerError
        Mode ``"spawn"`` and no Rerun viewer on PATH, no display to show it on, or a
        viewer that did not start.

    Notes
    -----
    Use as a context manager, or call `close` at the end: it flushes and, for a file,
    writes the footer that lets Rerun open the file as a store.
    """

    def __init__(
        self,
        path: Path | None,
        *,
        mode: Literal["save", "spawn"] = "save",
        application_id: str = "tremor-rig",
        recording_id: str,
        urdf_dir: Path,
        geometry: PlatformGeometry,
        runs: Sequence[str],
    ) -> None:
        runs = tuple(runs)
        if not runs:
            raise RerunRecordingError("runs must name at least one run, got none")
        for run in runs:
            if not run or not run.isidentifier():
                raise RerunRecordingError(
                    f"runs: {run!r} is not a valid run name (letters, digits, '_')"
                )
        if len(set(runs)) != len(runs):
            raise RerunRecordingError(f"runs must be distinct, got {list(runs)}")
        if mode not in ("save", "spawn"):
            raise RerunRecordingError(f"mode must be 'save' or 'spawn', got {mode!r}")
        if mode == "save" and path is None:
            raise RerunRecordingError("mode 'save' needs a path, got None")
        if mode == "spawn" and path is not None:
            raise RerunRecordingError(
                f"mode 'spawn' streams to a viewer and writes no file, got path {path}"
            )
        self.runs = runs
        self.geometry = geometry
        self._mode = mode
        self._models = {run: _RunModel(run, Path(urdf_dir), geometry) for run in runs}
        self._reference_run = runs[0]
        self._styled: set[str] = set()
        self._frame_columns: dict[tuple[str, int], list[rr.ComponentColumn]] = {}
        self._modelled: set[str] = set()
        self._closed = False
        home_tips = kinematics.horn_tips(geometry, np.zeros((1, 6)))[0]
        home_rods = kinematics.platform_points(geometry, np.zeros((1, 6)))[0] - home_tips
        self._home_rods = home_rods / np.linalg.norm(home_rods, axis=1, keepdims=True)
        self._ball_offsets = home_tips - geometry.base_anchors
        blueprint = _blueprint(list(self._models.values()))
        self._rec = rr.RecordingStream(application_id, recording_id=recording_id)
        if mode == "save":
            assert path is not None
            Path(path).parent.mkdir(parents=True, exist_ok=True)
            _save_with_default_blueprint(self._rec, Path(path), application_id, blueprint)
        else:
            self._spawn(blueprint)
        self._rec.send_recording_name(recording_id)
        self._rec.log("/", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)

    def _spawn(self, blueprint: rrb.Blueprint) -> None:
        if shutil.which("rerun") is None:
            raise ViewerError(
                "mode 'spawn': no Rerun viewer (the `rerun` executable) on PATH; install "
                "rerun-sdk where PATH finds it, or use mode 'save' and open the .rrd later"
            )
        # without a display the viewer dies after Rerun has waited ~10 s for it, and the
        # stream then waits for it for ever
        if sys.platform not in ("darwin", "win32") and not any(
            os.environ.get(name) for name in _DISPLAY_VARIABLES
        ):
            raise ViewerError(
                "mode 'spawn': no display for the Rerun viewer (DISPLAY and WAYLAND_DISPLAY "
                "are unset); use mode 'save' and open the .rrd where there is one"
            )
        try:
            self._rec.spawn(default_blueprint=blueprint)
        except RuntimeError as error:
            raise ViewerError(
                f"mode 'spawn': the Rerun viewer did not start: {_first_line(error)}"
            ) from error

    # -- context manager

    def __enter__(self) -> RerunRecording:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        self.close()

    def close(self) -> None:
        """Flush everything logged and close the sink (a file gets its footer). Idempotent.

        Raises
        ------
        ViewerError
            Mode ``"spawn"`` and the viewer has not taken the data within 30 s (it is gone).
        """
        if self._closed:
            return
        self._closed = True
        try:
            if self._mode == "save":
                self._rec.flush()
            else:
                self._rec.flush(timeout_sec=_SPAWN_FLUSH_S)
        except RuntimeError as error:
            raise ViewerError(
                f"mode 'spawn': the Rerun viewer did not take the recording: {_first_line(error)}"
            ) from error
        finally:
            self._rec.disconnect()
            del self._rec  # the stream is done with: the SDK may now drop it
            if self._mode == "save":
                _drop_closed_streams()

    def flush(self) -> None:
        """Write what is logged so far to the file (mode ``"save"``; a viewer takes it as it
        comes), so the stream's buffers do not grow over a long run."""
        if not self._closed and self._mode == "save":
            self._rec.flush()

    # -- logging

    def _check_run(self, run: str) -> _RunModel:
        if self._closed:
            raise RerunRecordingError("the recording is closed")
        model = self._models.get(run)
        if model is None:
            raise RerunRecordingError(
                f"run must be one of {list(self.runs)} (given at construction), got {run!r}"
            )
        return model

    def log_model(self, run: str) -> None:
        """Log the rig's URDF under ``/RUN`` as static data, at home. Once per run."""
        model = self._check_run(run)
        if run in self._modelled:
            return
        self._modelled.add(run)
        model.legs.log_urdf_to_recording(self._rec)
        model.platform.log_urdf_to_recording(self._rec)
        # hang the model's root frame below the run's entity frame, and the platform (a
        # separate tree: it is free) at home until the motion says otherwise
        self._rec.log(
            model.legs_path,
            rr.Transform3D(parent_frame=f"tf#/{run}", child_frame=model.base_frame),
            static=True,
        )
        self._rec.log(
            f"{model.platform_path}/home",
            rr.Transform3D(
                translation=[0.0, 0.0, self.geometry.home_height],
                parent_frame=model.base_frame,
                child_frame=model.platform_frame,
            ),
            static=True,
        )

    def log_chunk(self, run: str, t: np.ndarray, columns: Mapping[str, np.ndarray]) -> None:
        """Log a chunk of steps of one run, column by column (`send_columns`).

        Parameters
        ----------
        run
            One of the runs given at construction.
        t
            Simulated time of each step, s, shape (n,).
        columns
            Any of `COLUMNS`, each with n rows, SI units: ``ref_angles``, ``sim_angles``
            (n, 3) rad, abad/exfl/supr; ``servo_angles`` (n, 6) rad; ``motor_voltage``
            V, ``motor_current`` A, ``servo_torque`` N m (n, 6); ``device_wrench`` (n, 6)
            ``[fx, fy, fz, tx, ty, tz]`` N, N m (leave it out for a run without device);
            ``loop_error`` (n,) m; ``platform_pose`` (n, 6), with ``servo_angles``, moves
            the model. ``ref_angles`` is logged for the first run only (the reference is
            shared).

        Raises
        ------
        RerunRecordingError
            An unknown run or column, a shape that does not fit, non-finite times, or
            ``platform_pose`` without ``servo_angles``.
        """
        model = self._check_run(run)
        t = np.asarray(t, dtype=float)
        if t.ndim != 1 or t.size == 0:
            raise RerunRecordingError(f"t must have shape (n,) with n > 0, got {t.shape}")
        if not np.all(np.isfinite(t)):
            raise RerunRecordingError("t must be finite, got NaN or inf")
        arrays = {name: self._column(name, value, t.size) for name, value in columns.items()}
        if "platform_pose" in arrays and "servo_angles" not in arrays:
            raise RerunRecordingError(
                "platform_pose needs servo_angles in the same chunk (the rods join both)"
            )
        times = [rr.TimeColumn(TIMELINE, duration=t)]
        if "ref_angles" in arrays and run == self._reference_run:
            for k, axis in enumerate(AXES):
                self._scalars(reference_path(axis), times,
                              arrays["ref_angles"][:, k] * _RAD_TO_DEG, ("reference",),
                              _RUN_COLOURS["reference"])
        if "sim_angles" in arrays:
            colour = _run_colour(run, self.runs.index(run))
            for k, axis in enumerate(AXES):
                self._scalars(wrist_path(run, axis), times,
                              arrays["sim_angles"][:, k] * _RAD_TO_DEG, (run,), colour)
        for name, entity, series, scale, _ in _SERIES:
            if name in arrays:
                self._scalars(f"/{run}/{entity}", times, arrays[name] * scale, series)
        if "device_wrench" in arrays:
            for entity, series, part, _ in _DEVICE:
                self._scalars(f"/{run}/{entity}", times, arrays["device_wrench"][:, part], series)
        if "platform_pose" in arrays:
            self._motion(model, t, arrays["servo_angles"], arrays["platform_pose"])

    def log_metrics(self, metrics: Mapping[str, Any]) -> None:
        """Log the metrics (metrics.json's shape) as a static markdown document ``/metrics``.

        Call again to replace them, e.g. once the suppression figures are known.
        """
        if self._closed:
            raise RerunRecordingError("the recording is closed")
        self._rec.log(
            "/metrics",
            rr.TextDocument(metrics_markdown(metrics), media_type=rr.MediaType.MARKDOWN),
            static=True,
        )

    # -- helpers

    @staticmethod
    def _column(name: str, value: np.ndarray, n: int) -> np.ndarray:
        width = COLUMNS.get(name)
        if width is None:
            close = difflib.get_close_matches(name, list(COLUMNS), n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise RerunRecordingError(
                f"columns: unknown column {name!r}{hint}; known: {', '.join(COLUMNS)}"
            )
        array = np.asarray(value, dtype=float)
        expected = (n,) if width == () else (n, width)
        if array.shape != expected:
            raise RerunRecordingError(
                f"columns: {name} must have shape {expected} (n = len(t)), got {array.shape}"
            )
        return array

    def _scalars(
        self,
        path: str,
        times: list[rr.TimeColumn],
        values: np.ndarray,
        names: tuple[str, ...],
        colour: tuple[int, int, int] | None = None,
    ) -> None:
        if path not in self._styled:
            self._styled.add(path)
            style = (rr.SeriesLines(names=list(names)) if colour is None
                     else rr.SeriesLines(names=list(names), colors=[colour]))
            self._rec.log(path, style, static=True)
        self._rec.send_columns(path, indexes=times, columns=rr.Scalars.columns(scalars=values))

    def _motion(
        self, model: _RunModel, t: np.ndarray, servo_angles: np.ndarray, poses: np.ndarray
    ) -> None:
        """The horns, rods and platform: 13 transforms a step, one entity, one call."""
        geometry = self.geometry
        n = t.size
        horns = _axis_angle(geometry.servo_axes, servo_angles)
        rods = kinematics.platform_points(geometry, poses) - kinematics.horn_tips(
            geometry, servo_angles
        )
        rods /= np.linalg.norm(rods, axis=-1, keepdims=True)
        # a rod's frame has the base frame's orientation at home: turn it onto the rod,
        # then see that turn from its horn
        balls = _quaternion_product(_conjugate(horns), _shortest_turn(self._home_rods, rods))
        platform = _euler_quaternions(poses[:, 3], poses[:, 4], poses[:, 5])
        quaternions = np.concatenate([horns, balls, platform[:, None]], axis=1)
        translations = np.empty((n, _JOINTS, 3))
        translations[:, :6] = geometry.base_anchors
        translations[:, 6:12] = self._ball_offsets
        translations[:, 12] = poses[:, :3] + np.array([0.0, 0.0, geometry.home_height])
        # every row names its frames (a transform is read as a whole); those columns are
        # built once per chunk length: they cost more than the numbers
        frames = self._frame_columns.get((model.run, n))
        if frames is None:
            frames = list(rr.Transform3D.columns(parent_frame=model.parent_frames * n,
                                                 child_frame=model.child_frames * n))
            self._frame_columns[(model.run, n)] = frames
        numbers = rr.Transform3D.columns(translation=translations.reshape(-1, 3),
                                         quaternion=quaternions.reshape(-1, 4))
        self._rec.send_columns(
            model.motion_path,
            indexes=[rr.TimeColumn(TIMELINE, duration=np.repeat(t, _JOINTS))],
            columns=[*numbers, *frames],
        )
