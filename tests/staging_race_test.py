"""Two runs into one output folder, interleaved at every line of rig.staging, in one process.

A second run (or a ``remove_stale`` clean-up) is started at the k-th line the first run
executes inside rig/staging.py, for every k, by a trace hook: the interleavings a loaded
machine produces only rarely are forced here one by one. Whatever the order, one run
writes the folder, the other is refused with OutputFolderError (never an OSError), the
winner's files are intact and nothing is left beside the folder.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable
from pathlib import Path
from types import FrameType
from typing import Any

import pytest

import rig.staging
from rig.errors import OutputFolderError
from rig.staging import MARKER, StagedFolder

STAGING_FILE = os.path.abspath(rig.staging.__file__)


def _write(out: Path, who: str) -> bool:
    """One whole run: reserve, write, commit; False if refused."""
    try:
        with StagedFolder(out) as staged:
            (staged.path / "who").write_text(who)
    except OutputFolderError:
        return False
    return True


def _run_interrupted_at(k: int, out: Path,
                        intruder: Callable[[], Any]) -> tuple[bool, Any, bool]:
    """Run "a" into ``out``, calling ``intruder`` at its k-th line in rig.staging.

    Returns (a wrote the folder, what the intruder returned, the intruder ran)."""
    seen = 0
    result: list[Any] = []

    def local(frame: FrameType, event: str, arg: object) -> Callable[..., Any] | None:
        nonlocal seen
        if event == "line":
            if seen == k and not result:
                result.append(intruder())  # tracing is off inside the hook
            seen += 1
        return local

    def hook(frame: FrameType, event: str, arg: object) -> Callable[..., Any] | None:
        return local if os.path.abspath(frame.f_code.co_filename) == STAGING_FILE else None

    sys.settrace(hook)
    try:
        a_wrote = _write(out, "a")
    finally:
        sys.settrace(None)
    return a_wrote, result[0] if result else None, bool(result)


def _every_line(tmp_path: Path, intruder_of: Callable[[Path], Callable[[], Any]],
                check: Callable[[Path, bool, Any], None]) -> int:
    k = 0
    while True:
        place = tmp_path / f"k{k}"
        place.mkdir()
        out = place / "out"
        a_wrote, intruded, ran = _run_interrupted_at(k, out, intruder_of(out))
        if not ran:
            return k
        check(out, a_wrote, intruded)
        assert sorted(os.listdir(place)) == ["out"], (k, os.listdir(place))
        assert (out / MARKER).is_file()
        k += 1


def test_a_second_run_at_any_line_of_the_first_one_wins_one_is_refused(
        tmp_path: Path) -> None:
    def check(out: Path, a_wrote: bool, b_wrote: bool) -> None:
        assert a_wrote != b_wrote, (a_wrote, b_wrote)
        assert (out / "who").read_text() == ("a" if a_wrote else "b")

    lines = _every_line(tmp_path, lambda out: lambda: _write(out, "b"), check)
    assert lines > 20  # the hook saw the whole of the first run


@pytest.mark.parametrize("clean", ["remove_stale", "check_then_remove_stale"])
def test_a_clean_up_at_any_line_of_a_run_never_removes_its_folder(
        tmp_path: Path, clean: str) -> None:
    def intruder_of(out: Path) -> Callable[[], None]:
        def intrude() -> None:
            if clean == "check_then_remove_stale":
                try:
                    StagedFolder.check(out)
                except OutputFolderError:
                    return
            StagedFolder.remove_stale(out)
        return intrude

    def check(out: Path, a_wrote: bool, _: None) -> None:
        assert a_wrote
        assert (out / "who").read_text() == "a"

    assert _every_line(tmp_path, intruder_of, check) > 20
