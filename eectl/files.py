"""Safe file input and atomic file output.

An input file is read only if it is a regular file of bounded size (a FIFO, a
device or /dev/zero is refused, not waited on).  An output file is either
absent, the old one, or complete; the files of one result are staged first and
then renamed into place together (:func:`write_set`).
"""

from __future__ import annotations

import json
import os
import stat
import tempfile
import time
from pathlib import Path

from eectl.budget import MAX_FILE_BYTES
from eectl.errors import RobotFileError

#: Temporary files older than this (seconds) were left by a killed run: removed.
STALE_TEMPORARY_S = 3600.0


def read_regular_file(path, limit: int, *, follow_links: bool = True, dir_fd: int | None = None) -> bytes:
    """The bytes of a regular file of at most ``limit`` bytes (``path`` relative to the folder
    ``dir_fd`` when given).

    Raises
    ------
    OSError
        If the file cannot be opened, is not a regular file (``errno`` unset,
        ``strerror`` says what it is) or is larger than ``limit``.
    """
    flags = os.O_RDONLY | os.O_NONBLOCK | (0 if follow_links else os.O_NOFOLLOW)
    fd = os.open(path, flags, dir_fd=dir_fd)
    try:
        info = os.fstat(fd)
        if not stat.S_ISREG(info.st_mode):
            raise OSError(None, "not a regular file")
        if info.st_size > limit:
            raise OSError(None, f"larger than {limit:,} bytes")
        with os.fdopen(fd, "rb", closefd=False) as f:
            data = f.read(limit + 1)
        if len(data) > limit:
            raise OSError(None, f"larger than {limit:,} bytes")
        return data
    finally:
        os.close(fd)


def read_robot_bytes(path) -> bytes:
    """A robot file's bytes, or RobotFileError naming the file (exit status 2)."""
    try:
        return read_regular_file(path, MAX_FILE_BYTES)
    except OSError as error:
        raise RobotFileError(path, "", f"cannot read the file ({error.strerror or error})") from None


def atomic_write_bytes(path, data: bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file and ``os.replace``."""
    write_set(Path(path).parent, {Path(path).name: data})


def write_set(folder, files: dict) -> None:
    """Write the files of one result (name -> bytes) into ``folder`` together.

    Every file is first staged as a temporary file beside its target; only when
    all are complete are they renamed into place, in the order given (put the
    file that refers to the others last).  On failure no target is touched and
    the temporaries are removed.  Temporaries of these names left by a killed
    run are removed first.
    """
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    remove_stale_temporaries(folder, names=files)
    staged = []
    try:
        for name, data in files.items():
            target = folder / name
            fd, tmp = tempfile.mkstemp(dir=folder, prefix=f".{name}.", suffix=".tmp")
            staged.append((tmp, target))
            os.fchmod(fd, _mode(target))
            with os.fdopen(fd, "wb") as f:
                f.write(data)
                f.flush()
                os.fsync(f.fileno())
        for tmp, target in staged:
            os.replace(tmp, target)
    except BaseException:
        for tmp, _ in staged:
            Path(tmp).unlink(missing_ok=True)
        raise


def remove_stale_temporaries(folder, names=None) -> None:
    """Remove ``.<name>.*.tmp`` files older than STALE_TEMPORARY_S (of ``names`` only, if given)."""
    cutoff = time.time() - STALE_TEMPORARY_S
    try:
        entries = list(os.scandir(folder))
    except OSError:
        return
    for entry in entries:
        if not (entry.name.startswith(".") and entry.name.endswith(".tmp")):
            continue
        if names is not None and not any(entry.name.startswith(f".{name}.") for name in names):
            continue
        try:
            if entry.is_file(follow_symlinks=False) and entry.stat(follow_symlinks=False).st_mtime < cutoff:
                os.unlink(entry.path)
        except OSError:
            pass  # another run removed it, or it is not ours to remove


def _mode(path: Path) -> int:
    """The existing file's permissions, else those the umask gives a new file
    (mkstemp would create it readable by its owner only)."""
    try:
        return path.stat().st_mode & 0o7777
    except OSError:
        umask = os.umask(0)
        os.umask(umask)
        return 0o666 & ~umask


def dumps_json(value) -> str:
    """The canonical JSON text of a document (sorted keys: byte-identical for equal input)."""
    return json.dumps(value, indent=2, sort_keys=True, allow_nan=False) + "\n"


def atomic_write_json(path, value) -> None:
    atomic_write_bytes(path, dumps_json(value).encode())
