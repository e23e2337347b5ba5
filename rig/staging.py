"""Output folders that appear whole or not at all, and never destroy what we did not write.

Every command that writes an output folder (run, batch, bode, workspace, ...) goes
through :class:`StagedFolder`, the one place these rules live:

* **Refused destinations.** ``/``, the working directory or one of its parents, a
  symbolic link, anything that is not a folder, a folder that holds one of the run's
  inputs (the scenario file, its recording), and an existing folder unless ``force`` is
  given *and* the folder carries tremor-rig's marker file (``.tremor-rig-output``):
  ``force`` replaces only a folder tremor-rig wrote.
* **Reserved at the start, checked again at the commit.** The run writes into a hidden
  sibling, ``.NAME.tremor-rig-staging``, which exists only while a run holds a lock on
  its marker file (``fcntl.flock``, released by the kernel when the process dies). A
  second run into the same place while the first is going is refused at once. At the
  commit the destination is checked again, the staging folder is renamed into place and
  a replaced folder is renamed aside before it is removed, so it is never half-deleted.
* **Nothing left behind.** A failed or interrupted run (SIGINT, and SIGTERM and SIGHUP,
  which the command line turns into the same interrupt) discards its staging folder;
  one killed outright (SIGKILL, the out-of-memory killer) leaves a staging folder whose
  lock nobody holds: the next run into the same place recognises it as stale and
  removes it.

Locks are POSIX ``flock``; the folders must be on a local file system.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import shutil
import tempfile
import uuid
import weakref
from collections.abc import Iterable
from pathlib import Path
from types import TracebackType

from rig.errors import OutputFolderError

__all__ = ["MARKER", "STAGING_SUFFIX", "StagedFolder"]

MARKER = ".tremor-rig-output"
"""The file that marks a folder as written by tremor-rig (``force`` replaces only these)."""
STAGING_SUFFIX = ".tremor-rig-staging"
"""``.NAME`` + this is the staging folder of the output folder ``NAME``."""
_MARKER_TEXT = "This folder was written by tremor-rig; `--force` may replace it.\n"


class StagedFolder:
    """A reserved staging folder for ``out_dir``: write into :attr:`path`, then commit.

    Parameters
    ----------
    out_dir
        The output folder to create (or replace, with ``force``).
    force
        Replace an existing ``out_dir``, provided tremor-rig wrote it (optional).
    keep
        Paths the run reads (scenario file, recordings): ``out_dir`` must neither be one
        of them nor hold one (optional).

    Raises
    ------
    OutputFolderError
        For a refused destination (see the module docstring) or one another run is
        writing; the staging folder is then not made.

    Notes
    -----
    Making the object reserves ``out_dir``; make it before long work, so a refusal comes
    at once. Use it as a context manager (commits when the block ends normally,
    discards when it raises) or call :meth:`commit` / :meth:`discard`. A staging folder
    never committed is also removed when the object is garbage-collected or the
    interpreter exits::

        staged = StagedFolder(out, force, keep=[scenario_file])
        ...  # long work
        with staged:
            (staged.path / "result.csv").write_text(...)
    """

    def __init__(self, out_dir: str | Path, force: bool = False,
                 keep: Iterable[str | Path] = ()) -> None:
        self.out_dir = Path(out_dir)
        self.force = force
        self.keep = tuple(Path(path) for path in keep)
        self.check(self.out_dir, force, self.keep)
        parent = Path(os.path.abspath(self.out_dir)).parent
        parent.mkdir(parents=True, exist_ok=True)
        self.path = parent / f".{self.out_dir.name}{STAGING_SUFFIX}"
        _clear_stale(parent, self.out_dir.name)
        self._lock = self._reserve()
        self._done = False
        self._finalizer = weakref.finalize(self, _discard, self.path, self._lock, os.getpid())

    @staticmethod
    def check(out_dir: str | Path, force: bool = False,
              keep: Iterable[str | Path] = ()) -> None:
        """Raise OutputFolderError if ``out_dir`` may not be written (module docstring)."""
        out = Path(out_dir)
        if out.is_symlink():
            raise OutputFolderError(f"{out}: the output folder is a symbolic link; give the "
                                    "folder itself")
        resolved = out.resolve()
        if resolved == Path(resolved.anchor):
            raise OutputFolderError(f"{out}: the output folder cannot be the root folder")
        cwd = Path.cwd().resolve()
        if resolved == cwd or resolved in cwd.parents:
            raise OutputFolderError(f"{out}: the output folder cannot be the working "
                                    "directory or one of its parents")
        for path in keep:
            kept = Path(path).resolve()
            if kept == resolved or resolved in kept.parents:
                raise OutputFolderError(f"{out}: the output folder would hold {path}, an "
                                        "input of this run")
        if not out.exists():
            return
        if not out.is_dir():
            raise OutputFolderError(f"{out}: exists and is not a folder (tremor-rig replaces "
                                    "only output folders it wrote)")
        if not force:
            raise OutputFolderError(f"{out}: output folder already exists (use --force to "
                                    "replace it)")
        if not (out / MARKER).is_file() or (out / MARKER).is_symlink():
            raise OutputFolderError(f"{out}: not an output folder of tremor-rig (no {MARKER} "
                                    "file): --force replaces only folders tremor-rig wrote")

    def _reserve(self) -> int:
        """Make the staging folder, exclusively, with its marker locked; returns the lock."""
        fresh = Path(tempfile.mkdtemp(prefix=f".{self.out_dir.name}.tremor-rig-new-",
                                      dir=self.path.parent))
        lock = -1
        try:
            fresh.chmod(0o755)  # mkdtemp's 0700 would make the finished folder private
            # The marker appears under its own name only once it is locked: a marker
            # seen unlocked is then always a killed run's, and another run clearing
            # stale folders never removes this one while it is being made.
            unlocked = fresh / f"{MARKER}.new"
            lock = os.open(unlocked, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
            fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)  # nobody else knows the name
            os.write(lock, _MARKER_TEXT.encode())
            os.rename(unlocked, fresh / MARKER)
            for _ in range(3):
                try:
                    os.rename(fresh, self.path)  # fails if a (non-empty) staging folder exists
                    return lock
                except OSError:
                    if not self.path.exists() or not _remove_if_stale(self.path):
                        break
            os.close(lock)
        except BaseException:
            if lock >= 0:
                with contextlib.suppress(OSError):
                    os.close(lock)
            shutil.rmtree(fresh, ignore_errors=True)
            raise
        shutil.rmtree(fresh, ignore_errors=True)
        raise OutputFolderError(f"{self.out_dir}: another tremor-rig run is writing this "
                                f"output folder (its staging folder {self.path.name} is in use)")

    def commit(self) -> None:
        """Check the destination again and move the staging folder into place. A folder
        it replaces is first renamed aside and removed only once the new one is in place."""
        if self._done:
            return
        try:
            self.check(self.out_dir, self.force, self.keep)
            retired = None
            if self.out_dir.exists():
                retired = self.path.parent / (f".{self.out_dir.name}.tremor-rig-replaced-"
                                              f"{uuid.uuid4().hex[:12]}")
                self.out_dir.rename(retired)
            self.path.rename(self.out_dir)
        except BaseException:
            self.discard()
            raise
        self._done = True
        self._finalizer.detach()
        os.close(self._lock)
        if retired is not None:
            shutil.rmtree(retired, ignore_errors=True)

    def discard(self) -> None:
        """Remove the staging folder and everything in it."""
        if not self._done:
            self._done = True
            self._finalizer()

    def __enter__(self) -> StagedFolder:
        return self

    def __exit__(self, kind: type[BaseException] | None, error: BaseException | None,
                 traceback: TracebackType | None) -> None:
        if kind is None:
            self.commit()
            return
        self.discard()
        if isinstance(error, OSError) and error.filename is None and error.errno:
            # a failed write (full disk, file-size limit) does not say where: name the folder
            raise OSError(error.errno, error.strerror, str(self.out_dir)) from error

    @staticmethod
    def remove_stale(out_dir: str | Path) -> None:
        """Remove what killed runs left beside ``out_dir`` (staging folders nobody holds)."""
        out = Path(os.path.abspath(out_dir))
        if out.parent.is_dir():
            _clear_stale(out.parent, out.name)


def _discard(path: Path, lock: int, owner: int) -> None:
    if os.getpid() != owner:  # a forked child never removes its parent's folder
        return
    shutil.rmtree(path, ignore_errors=True)
    with contextlib.suppress(OSError):
        os.close(lock)


def _remove_if_stale(folder: Path) -> bool:
    """Remove a staging-like folder whose marker nobody holds; False if it is in use."""
    marker = folder / MARKER
    try:
        lock = os.open(marker, os.O_RDONLY)
    except FileNotFoundError:
        return False
    try:
        try:
            fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            return False
        try:
            if os.stat(marker).st_ino != os.fstat(lock).st_ino:
                return True  # replaced meanwhile: let the caller look again
        except FileNotFoundError:
            return True
        graveyard = folder.parent / f"{folder.name.split('.tremor-rig-')[0]}.tremor-rig-stale-" \
                                    f"{uuid.uuid4().hex[:12]}"
        try:
            folder.rename(graveyard)
        except FileNotFoundError:
            return True
    finally:
        os.close(lock)
    shutil.rmtree(graveyard, ignore_errors=True)
    return True


def _clear_stale(parent: Path, name: str) -> None:
    """Remove the staging, half-made and replaced folders killed runs left for ``name``."""
    prefix = f".{name}"
    try:
        entries = list(parent.iterdir())
    except OSError:
        return
    for entry in entries:
        rest = entry.name[len(prefix):] if entry.name.startswith(prefix) else None
        if rest is None or not entry.is_dir() or entry.is_symlink():
            continue
        if rest == STAGING_SUFFIX or rest.startswith(".tremor-rig-new-"):
            _remove_if_stale(entry)
        elif rest.startswith((".tremor-rig-stale-", ".tremor-rig-replaced-")) and \
                (entry / MARKER).is_file():
            shutil.rmtree(entry, ignore_errors=True)
