"""A window of a recording read in blocks (rig.imu._read_window) against the whole-file read.

The reference is the whole-file path: every row read by the columnar reader, then the
window kept by `_finish`, as a recording without a window is read. The block read must
give the same arrays, bit for bit, and the same report (or the same one-line error), for
the bundled recordings and for generated files with the window on a block's edge, gaps
across blocks and glitches at the window's edges; and its memory must not grow with the
file.
"""

from __future__ import annotations

import tracemalloc
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rig import imu
from rig.errors import RecordingError
from rig.imu import STANDARD_GRAVITY, load_recording_with_report
from rig.recording_quality import RecordingPolicy

DATA = Path(imu.__file__).parent / "data"
SHARED = Path(__file__).resolve().parents[2] / "shared" / "data"
"""The project's shared data beside the repository, where it is laid (CI, the main tree);
rig/data holds the same files."""
FOLDERS = [DATA, *([SHARED] if SHARED.is_dir() else [])]
BUNDLED = [("paradigma_ppp/ppp_wrist_imu_300-360s.csv", "paradigma"),
           ("pdkit_cloudupdrs/subject2458_rest_left_hand.csv", "pdkit"),
           ("pdkit_cloudupdrs/subject2458_rest_right_hand.csv", "pdkit")]


def _whole_file(path: Path, format: str, policy: RecordingPolicy) -> tuple[Any, dict]:
    """The reference: the whole file read, then `_finish` keeps the window."""
    where, report = str(path), {}
    if format == "pdkit":
        fast = imu._read_columnar(path, None, 5)
        stamps = fast[0].astype(np.uint64, copy=False)
        t = (stamps.astype(np.int64) - np.int64(stamps[0])).astype(float) * 1e-9
        recording = imu._finish(where, "pdkit", t, np.column_stack(fast[1:4]), None,
                                "timestamp_ns", ("acc_x", "acc_y", "acc_z"), 4.0, "m/s^2",
                                first_row=1, policy=policy, report=report)
        return recording, report
    if format == "paradigma":
        names = ("t_s", *imu._PARADIGMA_ACC, *imu._PARADIGMA_GYRO)
        table = np.column_stack(imu._read_columnar(path, names, None))
        recording = imu._finish(where, "paradigma", table[:, 0] - table[0, 0],
                                table[:, 1:4] * STANDARD_GRAVITY, np.deg2rad(table[:, 4:7]),
                                names[0], names[1:4], 4.0, "g", names[4:7], policy=policy,
                                report=report, gyro_unit="deg/s")
        return recording, report
    header = imu._columnar_header(path)
    gyro = "gyr_x_radps" in header
    names = ("t_s", *imu._CSV_ACC, *(imu._CSV_GYRO if gyro else ()))
    table = np.column_stack(imu._read_columnar(path, names, len(header)))
    recording = imu._finish(where, "csv", table[:, 0] - table[0, 0], table[:, 1:4],
                            table[:, 4:7] if gyro else None, names[0], names[1:4], 4.0,
                            "m/s^2", names[4:7] if gyro else None, policy=policy,
                            report=report)
    return recording, report


def _outcome(load) -> tuple[str, Any]:
    try:
        return "ok", load()
    except RecordingError as error:
        return "error", str(error)


def _assert_same(path: Path, format: str, policy: RecordingPolicy, block_bytes: int) -> str:
    expected = _outcome(lambda: _whole_file(path, format, policy))
    got = _outcome(lambda: load_recording_with_report(path, format, policy,
                                                      block_bytes=block_bytes))
    assert got[0] == expected[0], (got, expected)
    if got[0] == "error":
        if "holds no samples" in expected[1]:
            # the one message that differs, as before this reader: the block read (like
            # the reader it replaced) stops at the window's end, so the span it names is
            # that of the rows before the end, not the whole file's
            ours, theirs = got[1].split("(the recording spans "), expected[1].split(
                "(the recording spans ")
            assert ours[0] == theirs[0]
            assert ours[1] == f"{_span_before(path, format, policy.window_s[1]):.4g} s)"
        else:
            assert got[1] == expected[1]
        return "error"
    (recording, report), (reference, reference_report) = got[1], expected[1]
    assert report == reference_report
    assert recording.rate_hz == reference.rate_hz
    for name in ("t", "acc", "gyro"):
        ours, theirs = getattr(recording, name), getattr(reference, name)
        assert (ours is None) == (theirs is None), name
        if ours is not None:
            assert ours.shape == theirs.shape and ours.tobytes() == theirs.tobytes(), name
    return "ok"


def _span_before(path: Path, format: str, stop: float) -> float:
    """Time of the last row before ``stop``, from the first row (np.loadtxt's parse)."""
    if format == "pdkit":
        stamps = np.loadtxt(path, delimiter=",", usecols=0, dtype=np.int64)
        t = (stamps - stamps[0]).astype(float) * 1e-9
    else:
        t = np.loadtxt(path, delimiter=",", skiprows=1, usecols=0)
        t = t - t[0]
    return float(t[t < stop][-1])


@pytest.mark.parametrize("folder", FOLDERS, ids=[folder.parent.name for folder in FOLDERS])
@pytest.mark.parametrize(("name", "format"), BUNDLED)
def test_bundled_windows_read_in_blocks_are_the_whole_file_read(folder, name, format) -> None:
    path = folder / name
    if not path.is_file():
        pytest.fail(f"{path} is missing")
    outcomes = []
    for window in [(0.0, 8.0), (3.0, 13.0), (10.0, 14.0), (20.0, 35.0), (25.0, 1e6),
                   (0.0, 1e6), (1e5, 2e5)]:
        for block_bytes in (300, 4096, 65536, None):
            outcomes.append(_assert_same(path, format, RecordingPolicy(window_s=window),
                                         block_bytes or 1 << 20))
    assert "ok" in outcomes and "error" in outcomes  # (1e5, 2e5) holds no samples


def _write(path: Path, t: np.ndarray, acc: np.ndarray, gyro: np.ndarray | None) -> list[int]:
    """Our csv format (%.17g: every bit kept); the byte offset of each data row."""
    names = ["t_s", *imu._CSV_ACC, *(imu._CSV_GYRO if gyro is not None else [])]
    table = np.column_stack([t, acc] + ([gyro] if gyro is not None else []))
    lines = [",".join(names)] + [",".join(f"{v:.17g}" for v in row) for row in table]
    text = "\n".join(lines) + "\n"
    path.write_text(text)
    offsets, position = [], len(lines[0]) + 1
    for line in lines[1:]:
        offsets.append(position)
        position += len(line) + 1
    return offsets


@st.composite
def _cases(draw):
    n = draw(st.integers(300, 1200))
    rate = 100.0
    keep = np.ones(n, dtype=bool)
    for _ in range(draw(st.integers(0, 3))):  # gaps: runs of dropped samples
        at, length = draw(st.integers(5, n - 10)), draw(st.integers(1, 60))
        keep[at:at + length] = False
    rows = np.flatnonzero(keep)
    edge = draw(st.integers(0, rows.size - 1))  # a data row that starts a block
    return dict(rate=rate, rows=rows, edge=edge,
                gyro=draw(st.booleans()),
                spikes=draw(st.lists(st.integers(-3, 3), max_size=3)),
                spike_at=draw(st.sampled_from(["start", "stop", "edge"])),
                start_at_edge=draw(st.booleans()),
                length_s=draw(st.floats(0.05, 12.0)),
                offset_s=draw(st.floats(0.0, 3.0)),
                block_bytes=draw(st.one_of(st.none(), st.integers(40, 6000))),
                gaps=draw(st.sampled_from(["interpolate", "longest", "refuse"])),
                max_gap_s=draw(st.sampled_from([None, 0.2, 1.0])),
                glitches=draw(st.sampled_from(["refuse", "remove"])),
                origin=draw(st.sampled_from([0.0, 7.25, 1.7e9])))


@settings(max_examples=120)
@given(case=_cases())
def test_generated_windows_read_in_blocks_are_the_whole_file_read(tmp_path_factory,
                                                                   case) -> None:
    rows, rate = case["rows"], case["rate"]
    t = rows / rate
    acc = np.column_stack([0.3 * np.sin(2 * np.pi * 5 * t), 0.2 * np.cos(2 * np.pi * 3 * t),
                           np.full(t.size, STANDARD_GRAVITY)])
    gyro = (np.column_stack([0.2 * np.cos(2 * np.pi * 5 * t), 0.1 * np.sin(t), 0 * t])
            if case["gyro"] else None)
    edge_t = t[case["edge"]]
    start = edge_t if case["start_at_edge"] else case["offset_s"]
    stop = start + case["length_s"]
    centre = {"start": start, "stop": stop, "edge": edge_t}[case["spike_at"]]
    near = int(np.searchsorted(t, centre))
    for shift in case["spikes"]:  # glitches near the window's edges or a block's
        k = min(max(near + shift, 0), t.size - 1)
        acc[k, 1] += 30.0
    path = tmp_path_factory.mktemp("w") / "r.csv"
    offsets = _write(path, t + case["origin"], acc, gyro)
    block = case["block_bytes"] or offsets[case["edge"]]  # None: a block ends at edge
    policy = RecordingPolicy(window_s=(float(start), float(stop)), gaps=case["gaps"],
                             max_gap_s=case["max_gap_s"], glitches=case["glitches"])
    _assert_same(path, "csv", policy, max(block, 1))


def _long_file(path: Path, seconds: float) -> Path:
    t = np.arange(int(seconds * 100)) / 100.0
    acc = np.column_stack([0.3 * np.sin(2 * np.pi * 5 * t), 0 * t,
                           np.full(t.size, STANDARD_GRAVITY)])
    _write(path, t, acc, None)
    return path


def _traced_peak(load) -> int:
    tracemalloc.start()
    try:
        load()
        return tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


def test_a_late_window_costs_the_same_in_a_file_four_times_longer(tmp_path) -> None:
    """Python-side peak (numpy and the blocks' bytes, tracemalloc) of a 20 s window at the
    end of a 400 s and a 1600 s file: the same within 30 %, and a tenth or less of what the
    whole-file read holds (the reference, which grows with the file)."""
    short = _long_file(tmp_path / "short.csv", 400)
    long = _long_file(tmp_path / "long.csv", 1600)
    peaks = {}
    for name, path, seconds in (("short", short, 400), ("long", long, 1600)):
        policy = RecordingPolicy(window_s=(seconds - 25.0, seconds - 5.0))
        peaks[name] = _traced_peak(lambda p=path, q=policy: load_recording_with_report(
            p, "csv", q, block_bytes=1 << 16))
        peaks[name + "_whole"] = _traced_peak(lambda p=path, q=policy: _whole_file(p, "csv", q))
    assert peaks["long"] < 1.3 * peaks["short"], peaks
    assert peaks["long_whole"] > 1.8 * peaks["short_whole"], peaks  # the reference grows
    assert peaks["long"] < 0.1 * peaks["long_whole"], peaks


def test_a_nan_before_the_window_is_still_named_and_one_after_it_not_read(tmp_path) -> None:
    t = np.arange(3000) / 100.0
    acc = np.column_stack([0 * t, 0 * t, np.full(t.size, STANDARD_GRAVITY)])
    policy = RecordingPolicy(window_s=(10.0, 13.0))
    before = acc.copy()
    before[500, 1] = np.nan
    _write(tmp_path / "before.csv", t, before, None)
    with pytest.raises(RecordingError, match=r"NaN in column acc_y_mps2, row 502$"):
        load_recording_with_report(tmp_path / "before.csv", "csv", policy, block_bytes=2000)
    after = acc.copy()
    after[2900, 1] = np.nan  # past the window and its block: never read, as before
    _write(tmp_path / "after.csv", t, after, None)
    _write(tmp_path / "clean.csv", t, acc, None)
    got, report = load_recording_with_report(tmp_path / "after.csv", "csv", policy,
                                             block_bytes=2000)
    clean, clean_report = load_recording_with_report(tmp_path / "clean.csv", "csv", policy)
    assert got.acc.tobytes() == clean.acc.tobytes() and report == clean_report


def test_a_nan_timestamp_before_the_window_is_named_not_dropped(tmp_path) -> None:
    """The reader used to drop such a row silently (its time is not before the window's
    end); the whole-file read names it, and so does the block read now."""
    t = np.arange(3000) / 100.0
    acc = np.column_stack([0 * t, 0 * t, np.full(t.size, STANDARD_GRAVITY)])
    t[700] = np.nan
    _write(tmp_path / "t.csv", t, acc, None)
    with pytest.raises(RecordingError, match=r"NaN in column t_s, row 702$"):
        load_recording_with_report(tmp_path / "t.csv", "csv",
                                   RecordingPolicy(window_s=(10.0, 12.0)), block_bytes=3000)


def test_a_bad_cell_just_after_the_window_is_refused_as_before(tmp_path) -> None:
    """A row pyarrow cannot parse in the block that passes the window's end sends the file
    to the row-by-row reader, which names it, as with the reader this one replaced."""
    t = np.arange(3000) / 100.0
    acc = np.column_stack([0 * t, 0 * t, np.full(t.size, STANDARD_GRAVITY)])
    path = tmp_path / "bad.csv"
    _write(path, t, acc, None)
    lines = path.read_text().splitlines()
    cells = lines[1351].split(",")  # the sample at 13.5 s, file row 1352
    cells[2] = "oops"
    lines[1351] = ",".join(cells)
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(RecordingError, match=r"row 1352, column acc_y_mps2: 'oops' is not a"):
        load_recording_with_report(path, "csv", RecordingPolicy(window_s=(10.0, 13.0)))


@pytest.mark.parametrize("block_bytes", [50, 700, 1 << 20])
def test_a_bom_crlf_and_blank_lines_read_in_blocks_as_whole(tmp_path, block_bytes) -> None:
    """The header's bytes (with the byte-order mark) go before every later block, CRLF
    ends are kept inside the lines and blank lines are skipped, as pyarrow does whole."""
    t = np.arange(1500) / 100.0
    acc = np.column_stack([0.3 * np.sin(2 * np.pi * 5 * t), 0 * t,
                           np.full(t.size, STANDARD_GRAVITY)])
    plain = tmp_path / "plain.csv"
    _write(plain, t, acc, None)
    lines = plain.read_text().splitlines()
    odd = tmp_path / "odd.csv"
    odd.write_bytes(b"\xef\xbb\xbf" + b"\r\n".join(
        line.encode() + (b"\r\n" if k % 97 == 5 else b"") for k, line in enumerate(lines))
        + b"\r\n")
    policy = RecordingPolicy(window_s=(3.0, 11.0))
    assert _assert_same(odd, "csv", policy, block_bytes) == "ok"
    ours, _ = load_recording_with_report(odd, "csv", policy, block_bytes=block_bytes)
    plain_read, _ = load_recording_with_report(plain, "csv", policy)
    assert ours.acc.tobytes() == plain_read.acc.tobytes()


@pytest.mark.parametrize("block_bytes", [37, 64, 1 << 20])
def test_a_block_of_empty_lines_is_skipped_not_sent_row_by_row(tmp_path, block_bytes) -> None:
    """pyarrow refuses a block holding only empty lines (it cannot tell the columns), which
    a headerless pdkit file ending in empty lines can leave: such a block is skipped, as
    the whole file's parse skips the lines, and the columnar read goes on."""
    stamps = 10**15 + 10_000_000 * np.arange(900)
    lines = [f"{s},0.1,0.2,9.8,3" for s in stamps]
    path = tmp_path / "pdkit.csv"
    path.write_text("\n".join(lines[:450]) + "\n\n\n\n" + "\n".join(lines[450:]) + "\n" * 200)
    window = (1.0, 100.0)  # up to the end of the file: every block is read
    read = imu._read_window(path, None, 5, window, imu._pdkit_channels, block_bytes)
    assert read is not None and read.t.size == 800
    assert _assert_same(path, "pdkit", RecordingPolicy(window_s=window), block_bytes) == "ok"


def test_a_headerless_block_of_six_columns_is_refused_as_in_a_whole_parse(tmp_path) -> None:
    """The first line of a pdkit file sets the columns for every block: a block whose rows
    all have six is not read as a file of six columns but refused, naming the first."""
    stamps = 10**15 + 10_000_000 * np.arange(900)
    lines = [f"{s},0.1,0.2,9.8,3" + (",7" if k >= 600 else "") for k, s in enumerate(stamps)]
    path = tmp_path / "six.csv"
    path.write_text("\n".join(lines) + "\n")
    block = len("\n".join(lines[:600])) + 1  # the second block starts at row 601
    assert imu._read_window(path, None, 5, (1.0, 100.0), imu._pdkit_channels, block) is None
    with pytest.raises(RecordingError, match=r"row 601 has 6 columns, expected 5"):
        load_recording_with_report(path, "pdkit", RecordingPolicy(window_s=(1.0, 100.0)),
                                   block_bytes=block)
