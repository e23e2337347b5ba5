"""IMU recordings: loaders for the bundled formats and the sensor-to-wrist axis mapping.

Every loader returns one `ImuRecording` in SI units (s, m/s^2, rad/s) on a uniform time
grid starting at 0. Three file formats are read:

``pdkit``
    PDkit / CloudUPDRS smartphone CSV, no header, five columns: timestamp in ns
    (arbitrary origin), acceleration x, y, z in m/s^2 with gravity, and a constant
    (undocumented, ignored). No gyroscope.
``paradigma``
    ParaDigMa-prepared CSV with header ``t_s, acc_x_g, acc_y_g, acc_z_g, gyr_x_degps,
    gyr_y_degps, gyr_z_degps``: seconds, g (gravity included), deg/s. Other columns are
    ignored.
``csv``
    Our own format. Header ``t_s, acc_x_mps2, acc_y_mps2, acc_z_mps2`` and optionally
    ``gyr_x_radps, gyr_y_radps, gyr_z_radps`` (all three or none): seconds, m/s^2 with
    gravity (specific force, +9.81 on an axis pointing up at rest), rad/s. Any other
    column is an error, so that a misspelt unit is not silently dropped. `write_csv`
    writes it.

Reading: pyarrow's columnar CSV parser, one block of whole lines at a time (4 MiB for a
whole file; a window in 1 MiB blocks, of which only the window's samples are kept, the
rows before it checked as the whole file's would be, and reading stops after it: memory
is one block plus the window, wherever the window lies in however long a file); a file
it cannot read cleanly is read again row by row and whole, so that the error names the
row and column.

Resampling: the rate is 1 / median sample period; every channel is linearly interpolated
onto ``t = k / rate`` from the first timestamp.

`load_recording` keeps the original rules: a gap longer than ``max_gap_periods`` median
periods (default 4) is refused rather than filled with invented samples.
`load_recording_with_report` applies a `RecordingPolicy` instead (window, units, gaps,
glitches; rig.recording_quality) and reports every bridged gap and detected glitch.

Plausibility checks (each a `RecordingError` naming the file): columns present and
numeric, no NaN or infinity, timestamps neither duplicated nor going back, pdkit
timestamps under 2^63 ns, at least 2 s, a sample rate of 10 Hz to 10 kHz, a median
|acceleration| within 0.7-1.3 g once converted from the stated unit, and gyroscope rates
that fit the stated unit (rig.recording_quality).
"""

from __future__ import annotations

import csv
import re
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from rig.errors import RecordingError, ScenarioError, shorten
from rig.recording_quality import (
    RecordingPolicy,
    check_acc_unit,
    check_gyro_unit,
    find_gaps,
    find_glitches,
    unit_factor,
)
from rig.signals import AXES

__all__ = [
    "FORMATS",
    "GRAVITY_RANGE_G",
    "MAX_GYRO_RADPS",
    "MIN_DURATION_S",
    "RATE_RANGE_HZ",
    "STANDARD_GRAVITY",
    "AxisMapping",
    "ImuRecording",
    "default_axis_mapping",
    "load_csv",
    "load_paradigma",
    "load_pdkit",
    "load_recording",
    "load_recording_with_report",
    "write_csv",
]

FORMATS: tuple[str, ...] = ("csv", "paradigma", "pdkit")
STANDARD_GRAVITY = 9.80665
"""m/s^2 per g."""

MIN_DURATION_S = 2.0
RATE_RANGE_HZ = (10.0, 10_000.0)
GRAVITY_RANGE_G = (0.7, 1.3)
MAX_GYRO_RADPS = 35.0

_CSV_TIME = "t_s"
_CSV_ACC = ("acc_x_mps2", "acc_y_mps2", "acc_z_mps2")
_CSV_GYRO = ("gyr_x_radps", "gyr_y_radps", "gyr_z_radps")
_PARADIGMA_ACC = ("acc_x_g", "acc_y_g", "acc_z_g")
_PARADIGMA_GYRO = ("gyr_x_degps", "gyr_y_degps", "gyr_z_degps")


@dataclass(frozen=True, eq=False)
class ImuRecording:
    """An IMU recording in SI units on a uniform time grid.

    Attributes
    ----------
    t : (N,) array
        Sample times in s, ``t[k] = k / rate_hz``.
    acc : (N, 3) array
        Specific force (acceleration minus gravity, what an accelerometer measures) in the
        sensor frame, m/s^2. At rest the axis pointing up reads +9.81.
    gyro : (N, 3) array or None
        Angular rate in the sensor frame, rad/s; None when the sensor had no gyroscope.
    rate_hz : float
        Sample rate.
    source : str
        The file it came from, or a description such as ``"<simulate_imu>"``.
    format : str
        One of `FORMATS`: the file format, or the conventions it follows.
    """

    t: np.ndarray
    acc: np.ndarray
    gyro: np.ndarray | None
    rate_hz: float
    source: str
    format: str

    def __post_init__(self) -> None:
        where = self.source
        t = np.array(self.t, dtype=float)
        acc = np.array(self.acc, dtype=float)
        if t.ndim != 1 or t.size < 2:
            raise RecordingError(f"{where}: t must be one-dimensional with >= 2 samples")
        if acc.shape != (t.size, 3):
            raise RecordingError(f"{where}: acc must have shape ({t.size}, 3), got {acc.shape}")
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(acc))):
            raise RecordingError(f"{where}: non-finite time or acceleration")
        expected = np.arange(t.size) / float(self.rate_hz)
        if not np.allclose(t, expected, rtol=0, atol=1e-6 / float(self.rate_hz)):
            raise RecordingError(f"{where}: t must be k / rate_hz from 0 (uniform grid)")
        t.setflags(write=False)
        acc.setflags(write=False)
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "acc", acc)
        object.__setattr__(self, "rate_hz", float(self.rate_hz))
        if self.gyro is not None:
            gyro = np.array(self.gyro, dtype=float)
            if gyro.shape != acc.shape:
                raise RecordingError(
                    f"{where}: gyro must have shape {acc.shape}, got {gyro.shape}"
                )
            if not np.all(np.isfinite(gyro)):
                raise RecordingError(f"{where}: non-finite gyroscope values")
            gyro.setflags(write=False)
            object.__setattr__(self, "gyro", gyro)
        if self.format not in FORMATS:
            raise RecordingError(
                f"{where}: unknown format {self.format!r} (valid: {', '.join(FORMATS)})"
            )

    @property
    def dt(self) -> float:
        """Sample period in s."""
        return 1.0 / self.rate_hz

    @property
    def n_samples(self) -> int:
        """Number of samples N."""
        return int(self.t.size)

    @property
    def duration(self) -> float:
        """N / rate_hz, in s."""
        return self.n_samples / self.rate_hz


# --------------------------------------------------------------------------- loaders


def load_recording_with_report(
    path: str | Path, format: str, policy: RecordingPolicy | None = None, *,
    block_bytes: int | None = None,
) -> tuple[ImuRecording, dict[str, Any]]:
    """`load_recording` under a `RecordingPolicy` (gaps, glitches, units, window), also
    returning what was found and done: ``window_s``, ``units``, ``gaps`` (each bridged
    gap), ``glitches`` (each glitch sample), ``stretch_s`` (with ``gaps: longest``).
    ``block_bytes``: the size of the blocks a window is read in (default 1 MiB; the
    result does not depend on it).

    Raises
    ------
    RecordingError
        One line naming the file, the problem and the key that would let it through.
    """
    policy = policy or RecordingPolicy()
    report: dict[str, Any] = {}
    loaders = {"pdkit": load_pdkit, "paradigma": load_paradigma, "csv": load_csv}
    if format not in loaders:
        raise RecordingError(
            f"{path}: unknown recording format {format!r} (valid: {', '.join(FORMATS)})"
        )
    recording = loaders[format](path, policy=policy, report=report, block_bytes=block_bytes)
    return recording, report


def load_recording(
    path: str | Path, format: str, *, max_gap_periods: float = 4.0
) -> ImuRecording:
    """Load an IMU recording in one of `FORMATS` (see the module docstring).

    Parameters
    ----------
    path : str or Path
        The CSV file.
    format : {"pdkit", "paradigma", "csv"}
        Its format.
    max_gap_periods : float, optional
        Longest gap between samples, in median sample periods, that is bridged by linear
        interpolation (default 4); a longer one is an error.

    Raises
    ------
    RecordingError
        One line naming the file and the problem.
    """
    loaders = {"pdkit": load_pdkit, "paradigma": load_paradigma, "csv": load_csv}
    if format not in loaders:
        raise RecordingError(
            f"{path}: unknown recording format {format!r} (valid: {', '.join(FORMATS)})"
        )
    return loaders[format](path, max_gap_periods=max_gap_periods)


def load_pdkit(
    path: str | Path, *, max_gap_periods: float = 4.0, policy: RecordingPolicy | None = None,
    report: dict[str, Any] | None = None, block_bytes: int | None = None,
) -> ImuRecording:
    """Load a PDkit / CloudUPDRS accelerometer CSV (ns, m/s^2, no gyroscope)."""
    where = str(path)
    names = ("timestamp_ns", "acc_x", "acc_y", "acc_z")
    window = _window(policy)
    if window is not None:
        read = _read_window(path, None, 5, window, _pdkit_channels, block_bytes)
        if read is not None:
            return _finish(where, "pdkit", read.t, read.acc, None, names[0], names[1:4],
                           max_gap_periods, "m/s^2", first_row=1, policy=policy,
                           report=report, window_read=read)
    fast = None if window is not None else _read_columnar(path, None, 5)
    if fast is not None:
        stamps = fast[0].astype(np.uint64, copy=False)
        _check_stamps(where, stamps, first_row=1)
        t = (stamps.astype(np.int64) - np.int64(stamps[0])).astype(float) * 1e-9
        acc = np.column_stack(fast[1:4])
        return _finish(where, "pdkit", t, acc, None, names[0], names[1:4], max_gap_periods,
                       "m/s^2", first_row=1, policy=policy, report=report)
    table = _read_rows(path)
    for number, row in enumerate(table, start=1):
        if len(row) != 5:
            raise RecordingError(
                f"{where}: row {number} has {len(row)} columns, expected 5 "
                "(timestamp_ns, acc_x, acc_y, acc_z, constant)"
            )
    try:
        integers = [int(row[0]) for row in table]
    except ValueError:
        integers = None
    stamps = None
    if integers is not None:
        _check_stamps(where, np.array(integers, dtype=object), first_row=1)
        stamps = np.array(integers, dtype=np.int64)
    columns = _numeric_columns(where, table, names, first_row=1)
    if stamps is not None:
        t = (stamps - stamps[0]).astype(float) * 1e-9
    else:
        t = (columns[:, 0] - columns[0, 0]) * 1e-9
    return _finish(
        where, "pdkit", t, columns[:, 1:4], None, names[0], names[1:4], max_gap_periods, "m/s^2",
        first_row=1, policy=policy, report=report,
    )


def load_paradigma(
    path: str | Path, *, max_gap_periods: float = 4.0, policy: RecordingPolicy | None = None,
    report: dict[str, Any] | None = None, block_bytes: int | None = None,
) -> ImuRecording:
    """Load a ParaDigMa-prepared IMU CSV (s, g, deg/s)."""
    where = str(path)
    names = ("t_s", *_PARADIGMA_ACC, *_PARADIGMA_GYRO)
    window = _window(policy)
    if window is not None:
        read = _read_window(path, names, None, window, _paradigma_channels, block_bytes)
        if read is not None:
            return _finish(
                where, "paradigma", read.t, read.acc, read.gyro, names[0], names[1:4],
                max_gap_periods, "g", names[4:7], policy=policy, report=report,
                gyro_unit="deg/s", window_read=read,
            )
    fast = None if window is not None else _read_columnar(path, names, None)
    if fast is not None:
        table = np.column_stack(fast)
    else:
        header, rows = _split_header(where, _read_rows(path))
        table = _select_columns(where, header, rows, names)
    t = table[:, 0] - table[0, 0]
    acc = table[:, 1:4] * STANDARD_GRAVITY
    gyro = np.deg2rad(table[:, 4:7])
    return _finish(
        where, "paradigma", t, acc, gyro, names[0], names[1:4], max_gap_periods, "g", names[4:7],
        policy=policy, report=report, gyro_unit="deg/s",
    )


def load_csv(
    path: str | Path, *, max_gap_periods: float = 4.0, policy: RecordingPolicy | None = None,
    report: dict[str, Any] | None = None, block_bytes: int | None = None,
) -> ImuRecording:
    """Load our own CSV format (s, m/s^2, optional rad/s)."""
    where = str(path)
    header = _columnar_header(path)
    known = (_CSV_TIME, *_CSV_ACC, *_CSV_GYRO)
    if header is not None and set(header) <= set(known):
        with_gyro = all(name in header for name in _CSV_GYRO)
        names = (_CSV_TIME, *_CSV_ACC, *(_CSV_GYRO if with_gyro else ()))
        complete = with_gyro or not any(n in header for n in _CSV_GYRO)
        window = _window(policy)
        if window is not None and complete:
            read = _read_window(path, names, len(header), window, _csv_channels, block_bytes)
            if read is not None:
                return _finish(
                    where, "csv", read.t, read.acc, read.gyro, names[0], names[1:4],
                    max_gap_periods, "m/s^2", names[4:7] if with_gyro else None,
                    policy=policy, report=report, window_read=read,
                )
        fast = (None if window is not None or not complete
                else _read_columnar(path, names, len(header)))
        if fast is not None:
            # the (N, 3) arrays straight from the columns, each column dropped once used:
            # no (N, 7) table beside them
            t = fast[0] - fast[0][0]
            acc = np.column_stack(fast[1:4])
            del fast[:4]
            gyro = np.column_stack(fast) if with_gyro else None
            del fast
            return _finish(
                where, "csv", t, acc, gyro,
                names[0], names[1:4], max_gap_periods, "m/s^2",
                names[4:7] if with_gyro else None, policy=policy, report=report,
            )
    header, rows = _split_header(where, _read_rows(path))
    known = (_CSV_TIME, *_CSV_ACC, *_CSV_GYRO)
    for name in header:
        if name not in known:
            raise RecordingError(
                f"{where}: unknown column {name!r} (valid: {', '.join(known)})"
            )
    present = [name for name in _CSV_GYRO if name in header]
    if present and len(present) != 3:
        raise RecordingError(
            f"{where}: gyroscope columns must be all three or none, found {', '.join(present)}"
        )
    names = (_CSV_TIME, *_CSV_ACC, *(_CSV_GYRO if present else ()))
    table = _select_columns(where, header, rows, names)
    t = table[:, 0] - table[0, 0]
    gyro = table[:, 4:7] if present else None
    return _finish(
        where, "csv", t, table[:, 1:4], gyro, names[0], names[1:4], max_gap_periods, "m/s^2",
        names[4:7] if present else None, policy=policy, report=report,
    )


def write_csv(recording: ImuRecording, path: str | Path) -> Path:
    """Write a recording in our own ``csv`` format (readable by `load_csv`)."""
    path = Path(path)
    names = [_CSV_TIME, *_CSV_ACC]
    columns = [recording.t[:, None], recording.acc]
    if recording.gyro is not None:
        names += list(_CSV_GYRO)
        columns.append(recording.gyro)
    np.savetxt(
        path, np.hstack(columns), delimiter=",", header=",".join(names), comments="", fmt="%.9g"
    )
    return path


def _read_rows(path: str | Path) -> list[list[str]]:
    """The non-blank rows of a CSV file, cells stripped."""
    path = Path(path)
    if not path.is_file():
        raise RecordingError(f"{path}: file not found")
    try:
        with path.open(newline="", encoding="utf-8-sig") as stream:
            rows = [
                [cell.strip() for cell in row]
                for row in csv.reader(stream)
                if any(cell.strip() for cell in row)
            ]
    except (UnicodeDecodeError, csv.Error) as error:
        raise RecordingError(f"{path}: not a readable CSV file ({shorten(str(error))})"
                             ) from None
    if not rows:
        raise RecordingError(f"{path}: file is empty")
    return rows


def _split_header(where: str, rows: list[list[str]]) -> tuple[list[str], list[list[str]]]:
    if _is_numeric_row(rows[0]):
        raise RecordingError(f"{where}: no header row (the first row is numbers)")
    header = rows[0]
    repeated = sorted({name for name in header if header.count(name) > 1})
    if repeated:
        raise RecordingError(f"{where}: the header names column {shorten(repeated[0])} more "
                             "than once")
    return header, rows[1:]


def _is_numeric_row(row: Sequence[str]) -> bool:
    try:
        [float(cell) for cell in row]
    except ValueError:
        return False
    return True


def _select_columns(
    where: str, header: list[str], rows: list[list[str]], names: Sequence[str]
) -> np.ndarray:
    for name in names:
        if name not in header:
            raise RecordingError(
                f"{where}: column {name} missing (found: {shorten(header)})"
            )
    if not rows:
        raise RecordingError(f"{where}: no data rows")
    indices = [header.index(name) for name in names]
    width = len(header)
    for number, row in enumerate(rows, start=2):
        if len(row) != width:
            raise RecordingError(
                f"{where}: row {number} has {len(row)} columns, the header has {width}"
            )
    table = [[row[i] for i in indices] for row in rows]
    return _numeric_columns(where, table, names, first_row=2)


def _numeric_columns(
    where: str, table: list[list[str]], names: Sequence[str], first_row: int
) -> np.ndarray:
    """Parse the first len(names) cells of every row as floats; errors name row + column."""
    width = len(names)
    try:
        return np.array([[float(cell) for cell in row[:width]] for row in table], dtype=float)
    except ValueError:
        pass
    for number, row in enumerate(table, start=first_row):
        for name, cell in zip(names, row[:width], strict=False):
            try:
                float(cell)
            except ValueError:
                raise RecordingError(
                    f"{where}: row {number}, column {name}: {shorten(cell)} is not a number"
                ) from None
    raise AssertionError("unreachable")  # pragma: no cover


_MAX_INT64 = np.iinfo(np.int64).max
_BLOCK_BYTES = 1 << 22
_WINDOW_BLOCK_BYTES = 1 << 20
"""A window is read in smaller blocks: reading stops sooner after it (never later than
pyarrow's own streaming reader did with 4 MiB blocks, so no row it read is new)."""


def _check_stamps(where: str, stamps: np.ndarray, first_row: int) -> None:
    """Integer ns timestamps must fit a signed 64-bit count (< 2^63)."""
    over = np.flatnonzero(stamps > _MAX_INT64) if stamps.dtype != object else np.flatnonzero(
        [value > _MAX_INT64 or value < -_MAX_INT64 - 1 for value in stamps])
    if over.size:
        k = int(over[0])
        raise RecordingError(
            f"{where}: timestamp_ns at row {k + first_row} is {int(stamps[k])}, beyond the "
            "largest 64-bit timestamp (2^63 - 1 ns): not a nanosecond time"
        )


def _window(policy: RecordingPolicy | None) -> tuple[float, float] | None:
    return None if policy is None else policy.window_s


def _first_line(path: str | Path) -> str | None:
    try:
        with Path(path).open(encoding="utf-8-sig") as stream:
            for line in stream:
                if line.strip():
                    return line.strip()
    except (OSError, UnicodeDecodeError):
        return None
    return None


def _columnar_header(path: str | Path) -> list[str] | None:
    """The header cells of a CSV file, or None when there is none to read."""
    line = _first_line(path)
    if line is None:
        return None
    cells = [cell.strip() for cell in next(csv.reader([line]))]
    return None if _is_numeric_row(cells) else cells


def _read_columnar(
    path: str | Path, names: Sequence[str] | None, width: int | None,
) -> list[np.ndarray] | None:
    """Every row's columns of a CSV file, parsed by pyarrow in 4 MiB blocks
    (`_column_blocks`), or None whenever it cannot read the file cleanly (the row-by-row
    reader then names the problem).

    ``names`` None: a headerless pdkit file (timestamp as uint64 + three floats);
    otherwise the named float columns.
    """
    kept: list[list[np.ndarray]] | None = None
    try:
        for columns in _column_blocks(path, names, width, _BLOCK_BYTES):
            kept = kept or [[] for _ in columns]
            for store, column in zip(kept, columns, strict=True):
                store.append(column)
    except _UnreadableError:
        return None
    if kept is None:
        return None
    out = []
    for store in kept:  # each column's blocks dropped once joined
        out.append(np.concatenate(store))
        store.clear()
    return out if out[0].size else None


class _UnreadableError(Exception):
    """pyarrow could not read the file cleanly: the row-by-row reader names the problem."""


def _column_blocks(
    path: str | Path, names: Sequence[str] | None, width: int | None, block_bytes: int,
) -> Iterator[list[np.ndarray]]:
    """The columns of each block of about ``block_bytes`` (whole lines) of a CSV file,
    parsed by pyarrow one block at a time, so that nothing is read ahead of the block in
    hand; `_UnreadableError` when pyarrow cannot read a block cleanly (see
    `_read_columnar` for ``names``)."""
    import pyarrow as pa
    from pyarrow import csv as arrow_csv

    line = _first_line(path)
    if line is None or (width is not None and len(line.split(",")) != width):
        raise _UnreadableError
    if names is None:
        included = ["f0", "f1", "f2", "f3"]
        types = {"f0": pa.uint64(), **{name: pa.float64() for name in included[1:]}}
    else:
        included = list(names)
        types = {name: pa.float64() for name in included}
    convert = arrow_csv.ConvertOptions(column_types=types, include_columns=included)
    if names is None:
        # headerless: every block has the first line's columns, as a whole file's parse
        # takes them from its first row (a block's own first row must not set them)
        count = width if width is not None else len(line.split(","))
        read = arrow_csv.ReadOptions(column_names=[f"f{i}" for i in range(count)],
                                     use_threads=False, encoding="utf-8")
    else:
        read = arrow_csv.ReadOptions(use_threads=False, encoding="utf-8")
    header = b""  # prepended to every block after the first, whose header pyarrow reads
    try:
        with Path(path).open("rb") as stream:
            rest = b""
            while True:
                data = stream.read(block_bytes)
                block = rest + data
                cut = block.rfind(b"\n") + 1 if data else len(block)
                if data and not cut:
                    rest = block  # a line longer than a block: read on
                    continue
                block, rest = block[:cut], block[cut:]
                if not block:
                    return
                if not block.translate(None, b"\r\n"):
                    continue  # only empty lines, which pyarrow skips (but not as a block)
                table = arrow_csv.read_csv(pa.py_buffer(header + block), read_options=read,
                                           convert_options=convert)
                if names is not None and not header:
                    header = _header_bytes(block)
                yield [table.column(i).to_numpy() for i in range(table.num_columns)]
    except (pa.ArrowInvalid, pa.ArrowTypeError, pa.ArrowKeyError, OSError, ValueError):
        raise _UnreadableError from None


def _header_bytes(block: bytes) -> bytes:
    """The start of a CSV file up to the end of its first line that is not empty."""
    start = 0
    while True:
        end = block.find(b"\n", start)
        if end < 0:
            return block
        if block[start:end].strip(b"\r").removeprefix(b"\xef\xbb\xbf"):
            return block[:end + 1]
        start = end + 1


_Channels = tuple[np.ndarray, np.ndarray, "np.ndarray | None"]
"""(t from the first sample in s, acc (N, 3), gyro (N, 3) or None), in the format's units."""


def _pdkit_channels(columns: list[np.ndarray], origin: Any) -> _Channels:
    stamps = columns[0].astype(np.uint64, copy=False)
    t = (stamps.astype(np.int64) - np.int64(origin)).astype(float) * 1e-9
    return t, np.column_stack(columns[1:4]), None


def _paradigma_channels(columns: list[np.ndarray], origin: Any) -> _Channels:
    return (columns[0] - origin, np.column_stack(columns[1:4]) * STANDARD_GRAVITY,
            np.deg2rad(np.column_stack(columns[4:7])))


def _csv_channels(columns: list[np.ndarray], origin: Any) -> _Channels:
    gyro = np.column_stack(columns[4:7]) if len(columns) == 7 else None
    return columns[0] - origin, np.column_stack(columns[1:4]), gyro


@dataclass(frozen=True)
class _WindowRead:
    """The samples of a window read block by block, and what `_finish`'s checks need of
    the rows before it (the rows with a time before the window's end, as read in order).

    ``rows_read``: those rows; ``skipped``: those before the window's first sample (for
    row numbers); ``spans_s``: the time of the last; ``bad``: per channel (t, acc x, y,
    z, gyro x, y, z), the first non-finite value's index among them and its kind;
    ``bad_time``: a non-finite timestamp (file row index, kind) before the last of them.
    """

    t: np.ndarray
    acc: np.ndarray
    gyro: np.ndarray | None
    rows_read: int
    skipped: int
    spans_s: float
    bad: dict[int, tuple[int, str]]
    bad_time: tuple[int, str] | None


def _kind(value: float) -> str:
    return "NaN" if np.isnan(value) else "non-finite value"


def _read_window(
    path: str | Path, names: Sequence[str] | None, width: int | None,
    window: tuple[float, float], channels: Callable[[list[np.ndarray], Any], _Channels],
    block_bytes: int | None = None,
) -> _WindowRead | None:
    """The samples with start <= t < stop of a CSV file, read in blocks: memory is one
    block plus the window, however long the file and wherever the window lies. Reading
    stops after the first block wholly past the window. None when pyarrow cannot read
    the file cleanly, or when no row falls before the window's end, as before (the
    row-by-row reader then reads the file and names the problem).

    The rows before the window are checked as the whole-file path checks them (a NaN or
    an infinity in any channel is an error naming its row) and then dropped.
    """
    start, stop = window
    pieces: list[_Channels] = []
    origin: Any = None
    rows = 0  # rows seen, in file order
    rows_read = 0  # rows with a time before stop
    skipped: int | None = None  # rows read before the window's first sample
    last_read = -1  # file index of the last row read
    spans_s = 0.0
    first_t: float | None = None  # t of the first row read, from which the window counts
    bad: dict[int, tuple[int, str]] = {}
    bad_time: tuple[int, str] | None = None
    try:
        for columns in _column_blocks(path, names, width,
                                       block_bytes or _WINDOW_BLOCK_BYTES):
            if not columns[0].size:
                continue
            if names is None:
                if np.any(columns[0] > _MAX_INT64):
                    return None  # the row-by-row reader names the row
                if origin is None:
                    origin = columns[0].astype(np.int64)[0]
                # the reader's own clock rounds the first stamp to a float (as before)
                elapsed = (columns[0].astype(np.int64) - np.int64(float(origin))) * 1e-9
            else:
                if origin is None:
                    origin = float(columns[0][0])
                    if not np.isfinite(origin):
                        return None  # nothing is before the end: read row by row, as before
                elapsed = columns[0] - origin
            t, acc, gyro = channels(columns, origin)
            before_stop = elapsed < stop
            index = np.flatnonzero(before_stop)
            if bad_time is None:
                odd = np.flatnonzero(~np.isfinite(t))
                if odd.size:
                    bad_time = (rows + int(odd[0]), _kind(t[odd[0]]))
            if index.size:
                every = index.size == t.size  # (the usual block: no copy for the checks)
                read_t = t if every else t[index]
                read_acc = acc if every else acc[index]
                read_gyro = gyro if every or gyro is None else gyro[index]
                if not (np.isfinite(read_acc).all() and np.isfinite(read_t).all()
                        and (read_gyro is None or np.isfinite(read_gyro).all())):
                    values = [read_t[:, None], read_acc, *([] if read_gyro is None
                                                           else [read_gyro])]
                    for number, block in enumerate(np.hstack(values).T):
                        wrong = np.flatnonzero(~np.isfinite(block))
                        if wrong.size and number not in bad:
                            bad[number] = (rows_read + int(wrong[0]), _kind(block[wrong[0]]))
                if first_t is None:
                    first_t = float(read_t[0])  # 0.0 but for a window ending before 0
                since = read_t - first_t
                inside = (since >= start) & (since < stop)
                if skipped is None and np.any(inside):
                    skipped = rows_read + int(np.argmax(inside))
                kept = index[inside]
                if kept.size or not pieces:  # (the first keeps the shapes if none is inside)
                    pieces.append((t[kept], acc[kept], None if gyro is None else gyro[kept]))
                last_read = rows + int(index[-1])
                spans_s = float(since[-1])
                rows_read += index.size
            rows += columns[0].size
            if np.all(elapsed >= stop):
                break
    except _UnreadableError:
        return None
    if not rows_read:
        return None
    if bad_time is not None and bad_time[0] > last_read:
        bad_time = None  # after every row read: not looked at, as any row after the window
    return _WindowRead(
        t=np.concatenate([piece[0] for piece in pieces]),
        acc=np.concatenate([piece[1] for piece in pieces]),
        gyro=None if pieces[0][2] is None else np.concatenate([piece[2] for piece in pieces]),
        rows_read=rows_read, skipped=rows_read if skipped is None else skipped,
        spans_s=spans_s, bad=bad, bad_time=bad_time,
    )


def _finish(
    where: str,
    format: str,
    t: np.ndarray,
    acc: np.ndarray,
    gyro: np.ndarray | None,
    time_name: str,
    acc_names: Sequence[str],
    max_gap_periods: float,
    acc_unit: str,
    gyro_names: Sequence[str] | None = None,
    first_row: int = 2,
    policy: RecordingPolicy | None = None,
    report: dict[str, Any] | None = None,
    gyro_unit: str = "rad/s",
    window_read: _WindowRead | None = None,
) -> ImuRecording:
    """Check plausibility, treat gaps and glitches, resample onto a uniform grid.

    ``first_row`` is the file row number of the first sample, for messages; ``policy``
    (default: a legacy one bridging gaps up to ``max_gap_periods``) says what to do with
    gaps, glitches, units and the window; findings go into ``report``. With
    ``window_read``, t, acc and gyro are already the window's samples (`_read_window`),
    and its findings on the rows before them are raised as the whole arrays' would be.
    """
    legacy = policy is None
    policy = policy or RecordingPolicy()
    report = {} if report is None else report
    if window_read is not None:
        _raise_window_findings(where, window_read, policy, t.size, time_name,
                               [*acc_names, *(gyro_names or ())], first_row)
        first_row += window_read.skipped
        report["window_s"] = [float(value) for value in policy.window_s or ()]
    else:
        t, acc, gyro, first_row = _whole_checks(
            where, t, acc, gyro, time_name, acc_names, gyro_names, first_row, policy, report)
    return _checked(where, format, t, acc, gyro, time_name, acc_names, max_gap_periods,
                    acc_unit, gyro_names, first_row, policy, report, gyro_unit, legacy)


def _raise_window_findings(
    where: str, read: _WindowRead, policy: RecordingPolicy, inside: int, time_name: str,
    names: Sequence[str], first_row: int,
) -> None:
    """`_whole_checks`'s errors, in its order, from what `_read_window` found."""
    if read.bad_time is not None:
        raise RecordingError(f"{where}: {read.bad_time[1]} in column {time_name}, "
                             f"row {read.bad_time[0] + first_row}")
    for number, name in enumerate(names, start=1):
        if number in read.bad:
            index, kind = read.bad[number]
            raise RecordingError(f"{where}: {kind} in column {name}, row {index + first_row}")
    if read.rows_read < 2:
        raise RecordingError(f"{where}: too short ({read.rows_read} sample); need at least 2 s")
    if inside < 2:
        start, stop = policy.window_s or (0.0, 0.0)
        raise RecordingError(
            f"{where}: input.recording.window_s [{start:g}, {stop:g}] s holds no samples "
            f"(the recording spans {read.spans_s:.4g} s)"
        )


def _whole_checks(
    where: str, t: np.ndarray, acc: np.ndarray, gyro: np.ndarray | None, time_name: str,
    acc_names: Sequence[str], gyro_names: Sequence[str] | None, first_row: int,
    policy: RecordingPolicy, report: dict[str, Any],
) -> tuple[np.ndarray, np.ndarray, np.ndarray | None, int]:
    """Every sample finite, at least 2, then the window kept (the samples of the whole
    file, or of its start up to the window's end)."""
    channels = {time_name: t, **{n: acc[:, i] for i, n in enumerate(acc_names)}}  # views
    if gyro is not None and gyro_names is not None:
        channels.update({n: gyro[:, i] for i, n in enumerate(gyro_names)})
    for name, values in channels.items():
        bad = np.flatnonzero(~np.isfinite(values))
        if bad.size:
            kind = "NaN" if np.isnan(values[bad[0]]) else "non-finite value"
            raise RecordingError(f"{where}: {kind} in column {name}, row {bad[0] + first_row}")
    if t.size < 2:
        raise RecordingError(f"{where}: too short ({t.size} sample); need at least 2 s")
    if policy.window_s is not None:
        start, stop = policy.window_s
        elapsed = t - t[0]
        inside = np.flatnonzero((elapsed >= start) & (elapsed < stop))
        if inside.size < 2:
            raise RecordingError(
                f"{where}: input.recording.window_s [{start:g}, {stop:g}] s holds no samples "
                f"(the recording spans {elapsed[-1]:.4g} s)"
            )
        first_row += int(inside[0])
        t, acc = t[inside], acc[inside]
        gyro = None if gyro is None else gyro[inside]
        report["window_s"] = [float(start), float(stop)]
    return t, acc, gyro, first_row


def _checked(
    where: str, format: str, t: np.ndarray, acc: np.ndarray, gyro: np.ndarray | None,
    time_name: str, acc_names: Sequence[str], max_gap_periods: float, acc_unit: str,
    gyro_names: Sequence[str] | None, first_row: int, policy: RecordingPolicy,
    report: dict[str, Any], gyro_unit: str, legacy: bool,
) -> ImuRecording:
    """The window's samples checked (time, rate, length, units), glitches and gaps
    treated, resampled onto a uniform grid."""
    steps = np.diff(t)
    back = np.flatnonzero(steps <= 0)
    if back.size:
        k = int(back[0]) + 1
        if steps[k - 1] == 0:
            raise RecordingError(
                f"{where}: duplicate timestamp at row {k + first_row} (the same "
                f"{t[k] - t[0]:.6g} s as row {k - 1 + first_row}, counted from the first sample)"
            )
        raise RecordingError(
            f"{where}: time does not increase at row {k + first_row} "
            f"({t[k] - t[0]:.6g} s after {t[k - 1] - t[0]:.6g} s, counted from the first sample)"
        )
    period = float(np.median(steps))
    rate = 1.0 / period
    if not RATE_RANGE_HZ[0] <= rate <= RATE_RANGE_HZ[1]:
        raise RecordingError(
            f"{where}: sample rate {rate:.4g} Hz is implausible for an IMU "
            f"(expected {RATE_RANGE_HZ[0]:g}-{RATE_RANGE_HZ[1]:g} Hz): check the {time_name} unit"
        )
    duration = float(t[-1] - t[0])
    if t.size < 20 or duration < MIN_DURATION_S:
        raise RecordingError(
            f"{where}: too short ({t.size} samples, {duration:.3g} s); "
            f"need at least {MIN_DURATION_S:g} s"
        )
    # units
    factor, acc_used, acc_stated = unit_factor("acc", acc_unit, policy)
    if factor != 1.0:  # x * 1.0 is x: no copy of it
        acc = acc * factor
    gravity_g = check_acc_unit(where, acc, acc_used, acc_stated)
    units: dict[str, Any] = {"acc": acc_used, "acc_stated": acc_stated,
                             "median_gravity_g": gravity_g}
    if gyro is not None:
        factor, gyro_used, gyro_stated = unit_factor("gyro", gyro_unit, policy)
        if factor != 1.0:
            gyro = gyro * factor
        units.update(gyro=gyro_used, gyro_stated=gyro_stated,
                     gyro_p999_radps=check_gyro_unit(where, gyro, gyro_used, gyro_stated))
    report["units"] = units
    # glitches
    glitch_channels = {name: ("acc", acc[:, i]) for i, name in enumerate(acc_names)}
    if gyro is not None and gyro_names is not None:
        glitch_channels.update({name: ("gyro", gyro[:, i]) for i, name in enumerate(gyro_names)})
    mask, glitches = find_glitches(glitch_channels, first_row, t)
    if glitches and (policy.glitches == "refuse" and not legacy):
        first = glitches[0]
        raise RecordingError(
            f"{where}: glitch at row {first['row']} (t = {first['t_s']:.4g} s): {first['column']} "
            f"= {first['value']:.4g} is a {first['rule']} ({len(glitches)} glitch samples in "
            "all); set input.recording.glitches: remove to drop and bridge them"
        )
    rows = np.arange(t.size) + first_row  # file rows of the samples kept
    if glitches and not legacy:
        for entry in glitches:
            entry["action"] = "removed, bridged linearly"
        keep = ~mask
        t, acc, rows = t[keep], acc[keep], rows[keep]
        gyro = None if gyro is None else gyro[keep]
    report["glitches"] = glitches if not legacy else []
    # gaps
    removed = {entry["row"] for entry in report["glitches"]}
    gaps = [(k, length) for k, length in find_gaps(t, period)  # not the removed glitches
            if not (removed and all(row in removed for row in range(rows[k - 1] + 1, rows[k])))]
    largest = policy.max_gap_s if policy.max_gap_s is not None else max_gap_periods * period
    bridged: list[dict[str, Any]] = []
    if policy.gaps == "longest" and gaps:
        edges = [0, *(k for k, _ in gaps), t.size]
        spans = [(edges[i], edges[i + 1]) for i in range(len(edges) - 1)]
        begin, end = max(spans, key=lambda span: t[span[1] - 1] - t[span[0]])
        report["stretch_s"] = [float(t[begin] - t[0]), float(t[end - 1] - t[0] + period)]
        t, acc, rows = t[begin:end], acc[begin:end], rows[begin:end]
        gyro = None if gyro is None else gyro[begin:end]
        duration = float(t[-1] - t[0])
        if t.size < 20 or duration < MIN_DURATION_S:
            raise RecordingError(
                f"{where}: the longest stretch without a gap is {duration:.3g} s; "
                f"need at least {MIN_DURATION_S:g} s"
            )
        gaps = []
    for k, length in gaps:
        if policy.gaps == "refuse" or length > largest:
            advice = ("set input.recording.gaps: interpolate (bridges gaps up to "
                      "input.recording.max_gap_s) or gaps: longest (the longest stretch "
                      "without a gap)" if policy.gaps == "refuse" else
                      f"set input.recording.max_gap_s: {length:.3g} or more to bridge it, "
                      "or input.recording.gaps: longest")
            raise RecordingError(
                f"{where}: gap of {length:.4g} s at t = {t[k - 1] - t[0]:.4g} s, more than "
                f"{largest / period:.3g} sample periods of {period:.4g} s: refusing to "
                f"interpolate; {advice}" if policy.gaps != "refuse" else
                f"{where}: gap of {length:.4g} s at t = {t[k - 1] - t[0]:.4g} s "
                f"({round(length / period) - 1} samples missing) and gaps: refuse; {advice}"
            )
        bridged.append({"t_s": float(t[k - 1] - t[0]), "duration_s": float(length),
                        "missing_samples": round(length / period) - 1,
                        "action": "bridged linearly"})
    report["gaps"] = bridged
    report["sample_rate_hz"] = rate
    n = int(np.floor((t[-1] - t[0]) * rate + 1e-9)) + 1
    grid = np.arange(n) / rate
    relative = t - t[0]

    def resample(values: np.ndarray) -> np.ndarray:
        return np.column_stack([np.interp(grid, relative, values[:, i]) for i in range(3)])

    return ImuRecording(
        t=grid,
        acc=resample(acc),
        gyro=None if gyro is None else resample(gyro),
        rate_hz=rate,
        source=where,
        format=format,
    )


# --------------------------------------------------------------------------- axis mapping

_AXIS_SPEC = re.compile(r"^([+-])([xyz])$")
_SENSOR_AXES = ("x", "y", "z")


@dataclass(frozen=True)
class AxisMapping:
    """Which sensor axis, with which sign, is the rotation axis of each wrist DOF.

    Each field is ``"+x"``, ``"-x"``, ``"+y"``, ``"-y"``, ``"+z"`` or ``"-z"``: the
    direction, in the sensor frame, of the axis about which a positive rotation of that
    DOF turns the hand (right-hand rule). The three wrist axes form the hand frame
    (abad = x, exfl = y, supr = z, paper eq. 1), so the mapping must use three different
    sensor axes and be right-handed: a left-handed set cannot come from a rigid mount and
    always means one sign is wrong.

    Raises
    ------
    ScenarioError
        On a malformed entry, a repeated sensor axis, or a left-handed set.
    """

    abad: str = "+x"
    exfl: str = "+y"
    supr: str = "+z"

    def __post_init__(self) -> None:
        used: dict[str, str] = {}
        for name in AXES:
            spec = getattr(self, name)
            match = _AXIS_SPEC.match(spec) if isinstance(spec, str) else None
            if match is None:
                raise ScenarioError(
                    f"axis mapping: {name} must be one of +x, -x, +y, -y, +z, -z, got {spec!r}"
                )
            axis = match.group(2)
            if axis in used:
                raise ScenarioError(
                    f"axis mapping: {used[axis]} and {name} both use sensor axis {axis}"
                )
            used[axis] = name
        if np.linalg.det(self.matrix()) < 0:
            raise ScenarioError(
                f"axis mapping {self.as_dict()} is left-handed: no rigid mounting gives it; "
                "flip the sign of one axis"
            )

    @classmethod
    def from_dict(cls, mapping: Mapping[str, str], where: str = "axis mapping") -> AxisMapping:
        """Build from e.g. ``{"abad": "+z", "exfl": "+x", "supr": "+y"}`` (all three keys)."""
        for key in mapping:
            if key not in AXES:
                raise ScenarioError(
                    f"{where}: unknown wrist axis {key!r} (valid: {', '.join(AXES)})"
                )
        missing = [name for name in AXES if name not in mapping]
        if missing:
            raise ScenarioError(f"{where}: {missing[0]} missing (need {', '.join(AXES)})")
        return cls(**{name: str(mapping[name]) for name in AXES})

    def as_dict(self) -> dict[str, str]:
        """The mapping as ``{axis: "+x", ...}``."""
        return {name: getattr(self, name) for name in AXES}

    def axis_vector(self, name: str) -> np.ndarray:
        """Unit rotation axis (3,) of one wrist DOF in the sensor frame."""
        spec = getattr(self, name)
        vector = np.zeros(3)
        vector[_SENSOR_AXES.index(spec[1])] = 1.0 if spec[0] == "+" else -1.0
        return vector

    def matrix(self) -> np.ndarray:
        """(3, 3) rotation: row i is wrist axis `AXES`[i] in sensor coordinates.

        Hand-frame components of a sensor-frame vector are ``matrix() @ v``; the inverse
        is the transpose.
        """
        return np.vstack([self.axis_vector(name) for name in AXES])


_DEFAULT_MAPPINGS: dict[str, dict[str, str]] = {
    # Phone lying flat in the palm, top edge towards the fingers: the screen normal (z)
    # is the palm normal, about which the hand abducts/adducts; the long edge (y) runs
    # along the forearm (supination/pronation); x is across the wrist (extension/flexion).
    "pdkit": {"abad": "+z", "exfl": "+x", "supr": "+y"},
    # ParaDigMa's documented watch frame: x along the forearm towards the hand, y across
    # the wrist, z out of the watch face (away from the arm). Minus y keeps it right-handed.
    "paradigma": {"abad": "+z", "exfl": "-y", "supr": "+x"},
    # Our own format: the sensor axes are the hand axes (abad = x, exfl = y, supr = z).
    "csv": {"abad": "+x", "exfl": "+y", "supr": "+z"},
}


def default_axis_mapping(format: str) -> AxisMapping:
    """The documented default `AxisMapping` of a recording format.

    ``pdkit``: abad +z, exfl +x, supr +y (phone flat in the palm, top towards the fingers).
    ``paradigma``: abad +z, exfl -y, supr +x (ParaDigMa's watch frame, x along the forearm).
    ``csv``: abad +x, exfl +y, supr +z (sensor frame = hand frame).

    Neither source documents how its sensor sat on the hand; these are choices, and a
    scenario can override them.
    """
    if format not in _DEFAULT_MAPPINGS:
        raise RecordingError(f"unknown recording format {format!r} (valid: {', '.join(FORMATS)})")
    return AxisMapping.from_dict(_DEFAULT_MAPPINGS[format])
