"""Writing files and directories whole or not at all: write to a temporary name, then rename.

Also the checks the command line makes on ``--out`` before anything runs.
"""

from __future__ import annotations

import json
import os
import shutil
import sys
import tempfile
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from .errors import ConfigError

#: Temporary files and directories of writes under way (removed by :func:`discard_pending`).
_PENDING: set[Path] = set()


def discard_pending() -> None:
    """Remove the temporary outputs of every write under way (before the process ends).

    For a process that must end at once (``usvhunt`` on Ctrl-C during a compilation),
    where the ``finally`` clauses of the writers will not run.
    """
    for tmp in list(_PENDING):
        if tmp.is_dir():
            shutil.rmtree(tmp, ignore_errors=True)
        else:
            tmp.unlink(missing_ok=True)


@contextmanager
def atomic_path(path: str | os.PathLike) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; on success rename it onto ``path``.

    The rename is atomic on POSIX, so a reader sees the old file or the complete new
    one, never a partial write; on error the temporary file is removed.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=path.suffix, dir=path.parent)
    os.close(fd)
    tmp_path = Path(tmp)
    _PENDING.add(tmp_path)
    os.chmod(tmp_path, 0o666 & ~_umask())  # mkstemp makes 0600; give the usual permissions
    try:
        yield tmp_path
        os.replace(tmp_path, path)
    except BaseException:
        tmp_path.unlink(missing_ok=True)
        raise
    finally:
        _PENDING.discard(tmp_path)


def write_text(path: str | os.PathLike, text: str) -> None:
    """Write ``text`` (UTF-8) atomically."""
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")


def write_json(path: str | os.PathLike, data: Any) -> None:
    """Write ``data`` as indented JSON atomically (NaN is refused: JSON has none)."""
    write_text(path, json.dumps(data, indent=2, allow_nan=False) + "\n")


def _nearest_existing(path: Path) -> Path:
    """``path`` or its closest ancestor that exists."""
    path = Path(os.path.abspath(path))
    while not path.exists() and path != path.parent:
        path = path.parent
    return path


def check_writable_in(place: Path, *, option: str, path: Path) -> None:
    """Refuse ``path`` unless files can be made in ``place`` (or its closest ancestor).

    ``place`` may not exist yet; then its closest existing ancestor is probed. The message
    names ``option`` and ``path``. The probe makes and removes one temporary directory
    there, so a read-only place, a parent that is a file or a missing permission is found
    before anything runs (``os.access`` says "writable" for root even on a read-only mount).
    """
    base = _nearest_existing(place)
    if not base.is_dir():
        raise ConfigError(f"{option} {str(path)!r}: cannot be created, {str(base)!r} is a file")
    try:
        probe = tempfile.mkdtemp(prefix=".usvhunt-probe-", dir=base)
    except OSError as exc:
        raise ConfigError(
            f"{option} {str(path)!r}: cannot write in {str(base)!r} ({exc.strerror})"
        ) from None
    os.rmdir(probe)


def _check_creatable(path: Path, option: str) -> None:
    """Refuse ``path`` unless it can be created in its parent (:func:`check_writable_in`).

    Outputs are written under a temporary name in the parent, then renamed.
    """
    check_writable_in(path.parent, option=option, path=path)


def check_output_dir(
    path: str | os.PathLike, *, force: bool, marker: str, option: str = "--out"
) -> Path:
    """Check, before anything runs, that ``path`` can become an output directory.

    Refused with one :class:`ConfigError` naming ``option`` and the path: an existing
    file; a directory that is not empty (unless ``force``); with ``force``, a non-empty
    directory without ``marker`` (a file an earlier usvhunt command wrote there), so that
    ``--force`` never deletes a directory usvhunt did not make, nor the current directory;
    a path that cannot be created or written. Returns the path.
    """
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise ConfigError(f"{option} {str(path)!r}: is a file, not a directory")
    if path.is_dir():
        try:
            empty = next(path.iterdir(), None) is None
        except OSError as exc:
            raise ConfigError(f"{option} {str(path)!r}: cannot read ({exc.strerror})") from None
        if not empty and not force:
            raise ConfigError(
                f"{option} {str(path)!r}: directory is not empty; choose a new directory, "
                f"or add --force to replace it whole"
            )
        here = Path.cwd().resolve()
        if not empty and (here == path.resolve() or path.resolve() in here.parents):
            raise ConfigError(
                f"{option} {str(path)!r}: is or holds the current directory; --force would "
                f"delete it under you, run from elsewhere"
            )
        if not empty and not (path / marker).is_file():
            raise ConfigError(
                f"{option} {str(path)!r}: --force replaces only a directory usvhunt wrote "
                f"(with {marker}); this one has none, remove it yourself if you mean it"
            )
    _check_creatable(path, option)
    return path


def check_output_file(path: str | os.PathLike, *, option: str = "--out") -> Path:
    """Check, before anything runs, that a file can be written at ``path``.

    Refused with one :class:`ConfigError`: a path that is a directory, or one whose
    directory cannot be created or written. An existing file is replaced (atomically).
    """
    path = Path(path)
    if path.is_dir():
        raise ConfigError(f"{option} {str(path)!r}: is a directory, give a file name")
    _check_creatable(path, option)
    return path


@contextmanager
def atomic_dir(path: str | os.PathLike) -> Iterator[Path]:
    """Yield a new temporary directory beside ``path``; on success it replaces ``path`` whole.

    Everything is written into the temporary directory; only when the block ends without
    an error (or KeyboardInterrupt) is an existing ``path`` moved aside, the new directory
    renamed onto ``path`` and the old one deleted. On error the temporary directory is
    removed and ``path`` is left as it was, so a reader never finds a half-written or
    mixed output directory.
    """
    path = Path(os.path.abspath(path))
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{path.name}.tmp-", dir=path.parent))
    _PENDING.add(tmp)
    os.chmod(tmp, 0o777 & ~_umask())  # mkdtemp makes 0700; give the usual permissions
    try:
        yield tmp
        if path.exists():
            old = Path(tempfile.mkdtemp(prefix=f".{path.name}.old-", dir=path.parent))
            os.replace(path, old / path.name)
            try:
                os.replace(tmp, path)
            except BaseException:
                os.replace(old / path.name, path)
                raise
            shutil.rmtree(old, ignore_errors=True)
        else:
            os.replace(tmp, path)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    finally:
        _PENDING.discard(tmp)


def _umask() -> int:
    umask = os.umask(0)
    os.umask(umask)
    return umask


#: What the compile notice announces [s], from the first runs with an empty cache in
#: docs/performance.md ("Compile latency"); ``speed`` compiles four kernels of one
#: configuration, ``vessel`` only a hull's small force functions for Python calls.
COMPILE_ESTIMATE = {
    "speed": "~15-40 s", "bench": "~15-40 s", "vessel": "~1 s",
    "default": "~8-15 s per kernel configuration",
}  # fmt: skip


class CompileNotice:
    """Say once per process, on stderr, that numba is compiling (not loading from cache).

    numba fires its ``numba:compile`` event only when a function is compiled, never when
    a kernel is loaded from the disk cache, so a warm run stays silent and the compiled
    core never prints anything itself. ``depth`` counts the compilations under way
    (they nest: a kernel compiles its parts); ``broken`` says that one ended by an
    exception (a Ctrl-C inside numba), after which the process must not run on.
    """

    shown = False

    def __init__(self, command: str) -> None:
        self.command = command
        self.started: float | None = None
        self.depth = 0
        self.broken = False

    def on_end(self, failed: bool = False) -> None:
        """A compilation ended (``failed``: by an exception)."""
        self.depth -= 1
        self.broken = self.broken or failed

    def on_start(self) -> None:
        """A compilation starts: say so, the first time in this process."""
        self.depth += 1
        if self.started is None:
            self.started = time.perf_counter()
        if not CompileNotice.shown:
            CompileNotice.shown = True
            from .engine import cache_writable

            estimate = COMPILE_ESTIMATE.get(self.command, COMPILE_ESTIMATE["default"])
            # Set up before any compile starts (a kernel's cache when it is built, a part's
            # before it compiles): without a writable cache every run compiles.
            after = (
                "cached afterwards"
                if cache_writable()
                else "not cached: no writable cache directory"
            )
            print(
                f"usvhunt: compiling kernels (first run, {estimate}; {after})...",
                file=sys.stderr,
                flush=True,
            )

    def listener(self):
        """A numba event listener calling :meth:`on_start`."""
        from numba.core import event

        notice = self

        class Listener(event.Listener):
            def on_start(self, ev) -> None:
                notice.on_start()

            def on_end(self, ev) -> None:
                notice.on_end(ev.is_failed)

        return Listener()
