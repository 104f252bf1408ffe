"""Safe file input and atomic file output.

An input file is read only if it is a regular file of bounded size (a FIFO, a
device or /dev/zero is refused, not waited on).  An output file is either
absent, the old one, or complete; the files of one result are staged first and
then renamed into place together (:func:`write_set`), and a command refuses,
before computing, a folder or target they could not be written to (:class:`Outputs`).
"""

from __future__ import annotations

import contextlib
import fnmatch
import json
import os
import stat
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

from eectl.errors import OptionError, RobotFileError
from eectl.limits import MAX_FILE_BYTES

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
            raise OSError(None, "a special file")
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


@dataclass(frozen=True)
class Outputs:
    """The files one command writes into its folder: ``names``, and ``patterns`` (fnmatch) for
    names made from the robot's (``map26_*.svg``).  Stated once beside the command, it is used
    both to refuse, before any computation, a folder or target they cannot be written to
    (`check`), and to write a result (`write`), which refuses a name not stated."""

    names: tuple[str, ...]
    patterns: tuple[str, ...] = ()

    def check(self, folder) -> None:
        """OptionError on ``out`` (exit status 2) if `unwritable` says why the files cannot be written."""
        problem = unwritable(folder, self.names, self.patterns)
        if problem:
            raise OptionError("out", problem)

    def write(self, folder, files: dict, remove=()) -> None:
        """`write_set` of ``files`` (name -> bytes or text), removing ``remove``; OptionError on
        ``out`` if the folder cannot be written after all."""
        stray = [name for name in [*files, *remove] if not self.covers(name)]
        if stray:
            raise ValueError(f"{stray[0]} is not among the files stated for this folder")
        encoded = {name: data if isinstance(data, bytes) else data.encode() for name, data in files.items()}
        try:
            write_set(folder, encoded, remove=remove)
        except OSError as error:
            problem = error.strerror if error.errno is None else f"cannot write in {folder} ({error.strerror})"
            raise OptionError("out", problem) from None

    def covers(self, name: str) -> bool:
        return name in self.names or any(fnmatch.fnmatchcase(name, p) for p in self.patterns)


def unwritable(folder, names=(), patterns=()) -> str | None:
    """Why files of ``names`` (or matching ``patterns``) cannot be written into ``folder``, or None.

    Refused: a folder on the way that is a file or a broken link; a name too long for the file
    system; a folder that cannot be created or written, found out by creating and removing a
    temporary file in the nearest folder that exists (permissions alone do not tell, for root
    or on a read-only file system); a target that is there and is not a regular file
    (`target_problem`).  Nothing is left behind.
    """
    folder = Path(folder)
    existing = folder
    try:
        while not existing.is_dir():
            if os.path.lexists(existing):
                return f"{existing} is {'a broken symbolic link' if not existing.exists() else 'not a folder'}"
            if existing == existing.parent:
                return f"{existing} does not exist"
            existing = existing.parent
        longest = max((len(os.fsencode(part)) for part in folder.relative_to(existing).parts), default=0)
        longest = max([longest, *(len(os.fsencode(name)) + TEMPORARY_EXTRA for name in names)])
        too_long = len(os.fsencode(str(folder))) + longest >= os.pathconf(existing, "PC_PATH_MAX")
        if too_long or longest > os.pathconf(existing, "PC_NAME_MAX"):
            return f"a file or folder name in {folder} is too long for the file system"
        fd, probe = tempfile.mkstemp(dir=existing, prefix=".eectl.", suffix=".tmp")
        os.close(fd)
        os.unlink(probe)
    except OSError as error:
        where = f"cannot create {folder}: " if existing != folder else ""
        return f"{where}cannot write in {existing} ({error.strerror or error})"
    return target_problem(folder, names, patterns) if existing == folder else None


#: The end of the name under which `write_set` keeps a target's old file until the set is in place.
KEPT = ".kept.tmp"

#: Characters a temporary file's name adds to its target's at most: ``.<name>.``, 8 random, `KEPT`.
TEMPORARY_EXTRA = 2 + 8 + len(KEPT)


def target_problem(folder, names=(), patterns=()) -> str | None:
    """A target in ``folder`` that is there and is not a regular file, and what it is, or None.

    A symbolic link is one: the set would replace it, not write through it (and a broken
    link points nowhere to write)."""
    folder = Path(folder)
    try:
        found = [folder / name for name in names]
        if patterns:
            with os.scandir(folder) as entries:
                found += [folder / e.name for e in entries if any(fnmatch.fnmatchcase(e.name, p) for p in patterns)]
        for path in found:
            with contextlib.suppress(FileNotFoundError):
                mode = path.lstat().st_mode
                if not stat.S_ISREG(mode):
                    return f"{path} is {_kind(mode)}, not a regular file"
    except OSError as error:
        return f"cannot look into {folder} ({error.strerror or error})"
    return None


def _kind(mode: int) -> str:
    kinds = [(stat.S_ISDIR, "a folder"), (stat.S_ISLNK, "a symbolic link"), (stat.S_ISFIFO, "a FIFO")]
    kinds += [(stat.S_ISSOCK, "a socket"), (stat.S_ISCHR, "a device"), (stat.S_ISBLK, "a device")]
    return next((what for test, what in kinds if test(mode)), "a special file")


def write_set(folder, files: dict, remove=()) -> None:
    """Write the files of one result (name -> bytes) into ``folder`` as one set.

    Every file is first staged as a temporary file beside its target; then every target is
    checked again (`target_problem`: absent or a regular file); only then are the names of
    ``remove`` (files of an earlier run the result no longer has) removed and the files renamed
    into place, in the order given (put the file that refers to the others last).  A failure
    while staging touches no target; a failure among the renames puts back every target already
    replaced or removed (each old file keeps a second name, a hard link, until the set is in
    place).  A run killed between two renames, or a failure of the putting back itself, can
    still leave a mixed set.  Temporaries of these names left by a killed run are removed first.
    """
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    remove_stale_temporaries(folder, names=[*files, *remove])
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
        problem = target_problem(folder, [*remove, *files])
        if problem:
            raise OSError(None, problem)
        _swap([(None, folder / name) for name in remove] + staged)
    finally:
        for tmp, _ in staged:
            Path(tmp).unlink(missing_ok=True)


def _swap(steps) -> None:
    """Rename each (temporary, target) into place, or remove the target where the temporary is
    None; on a failure, put back every target touched."""
    kept = []  # [target, the second name of its old file or None, whether the step was done]
    try:
        for tmp, target in steps:
            kept.append([target, _keep(target), False])
            if tmp is None:
                target.unlink(missing_ok=True)
            else:
                os.replace(tmp, target)
            kept[-1][2] = True
    except BaseException:
        for target, old, done in reversed(kept):
            with contextlib.suppress(OSError):
                if old is not None:
                    os.replace(old, target)
                elif done:
                    target.unlink()
        raise
    finally:
        for _, old, _ in kept:
            if old is not None:
                Path(old).unlink(missing_ok=True)


def _keep(target: Path) -> str | None:
    """A second name for the target's file (a hard link; where the file system has none, the file
    is moved there), or None if there is no file."""
    old = str(target.with_name(f".{target.name}.{os.urandom(4).hex()}{KEPT}"))
    try:
        os.link(target, old)
    except FileNotFoundError:
        return None
    except OSError:
        os.replace(target, old)
    return old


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
            info = entry.stat(follow_symlinks=False)
            # an old file's second name has that file's mtime; its ctime is when it was made
            changed = info.st_ctime if entry.name.endswith(KEPT) else info.st_mtime
            if entry.is_file(follow_symlinks=False) and changed < cutoff:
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
