"""Content-addressed cache of expensive results.

An entry is keyed by the sha256 of the robot file's bytes, the options that
change the result, and the versions of eectl and sympy.  Entries are JSON
files written atomically.  Whoever can write the cache folder can plant an
entry, so nothing read back is trusted: an entry counts only if it is a
regular file (not a link, FIFO or device) no larger than its kind's
`MAX_ENTRY_BYTES`, reached through no link inside the cache (the version and
shard folders are opened without following links, for reading and writing
alike), carries its own key and validates against the schema of its kind
(`eectl.store.schema`); anything else is a miss and is rebuilt.  Reading an entry
needs neither sympy nor numpy.
"""

from __future__ import annotations

import hashlib
import json
import os
import secrets
from importlib.metadata import version
from pathlib import Path

from eectl.store.files import read_regular_file, remove_stale_temporaries
from eectl.store.schema import is_valid
from eectl.version import __version__

#: Bumped when the layout of cached documents changes.
LAYOUT = 2
#: Largest entry of each kind read back or written, in bytes (reading one costs about 3 times its
#: size in memory when it is mostly text, 6 times when it is mostly numbers).  From the largest
#: entries measured on 2026-12-25 (compact JSON), with a margin; a larger study is not cached:
#: analysis: chains of 4-7 joints 0.097, 0.83, 5.6, 23.9 MB (x4.2 from 6 to 7), so 8 joints about
#: 100 MB; steer: the PRR at the 200,000 samples of MAX_SAMPLES 28 MB (11 columns), 8 joints 53 MB
#: (21 columns), 84 MB at the widest numbers; report-figures: the PRR 3.0 MB, an explicit n = 8,
#: m = 7 model about 70 MB (8 partitions of 28 psi and 42 (26) maps of 101 x 101 points);
#: reproduction 30 KB; robustness 294 bytes a re-planned trial (64 MB: 200,000 trials); sweep 265
#: bytes a partition at a point, analysed exactly (64 MB: 80,000 points of the PRR); math: one typeset
#: formula, at most 25 KB in the reports of robots/, 91 KB for a sum of 40 fractions (560
#: characters of LaTeX, more than a formula drawn whole: FOLD is 400).
MAX_ENTRY_BYTES = {
    "analysis": 128_000_000,
    "steer": 96_000_000,
    "report-figures": 96_000_000,
    "reproduction": 1_000_000,
    "robustness": 64_000_000,
    "sweep": 64_000_000,
    "math": 1_000_000,
}


def default_directory() -> Path | None:
    """``$EECTL_CACHE_DIR``, else ``$XDG_CACHE_HOME/eectl``, else ``~/.cache/eectl``;
    None when there is no home directory to put it in (then nothing is cached)."""
    if os.environ.get("EECTL_CACHE_DIR"):
        return Path(os.environ["EECTL_CACHE_DIR"])
    if os.environ.get("XDG_CACHE_HOME"):
        return Path(os.environ["XDG_CACHE_HOME"]) / "eectl"
    try:
        return Path.home() / ".cache" / "eectl"
    except (RuntimeError, KeyError):  # HOME unset and a uid without a passwd entry
        return None


#: Modules that only present results (the command line, the terminal, the report's page and its
#: figures), by path inside the package: what they compute is never cached, so a change there leaves
#: the cached analyses and plans valid.  reporting/maps.py and reporting/reproduction.py are not among
#: them: they compute the report's cached figure data and reproduction.
PRESENTATION = frozenset(
    {
        "__main__.py",
        "cli.py",
        "reporting/terminal.py",
        "reporting/render.py",
        "reporting/figure_set.py",
        "reporting/figures.py",
        "reporting/map_figures.py",
        "reporting/study_figures.py",
        "reporting/typeset.py",
    }
)


def _code_digest(package: Path = Path(__file__).parent.parent) -> str:
    """Digest of eectl's own source, so that a changed derivation never reads stale results."""
    digest = hashlib.sha256()
    for source in sorted(package.rglob("*.py")):
        if source.relative_to(package).as_posix() not in PRESENTATION:
            digest.update(source.read_bytes())
    return digest.hexdigest()


#: Taken once, when eectl is imported: a process that keeps running while the source changes
#: (a notebook, a long test run) keys its results by the code it runs, not by the files on disk.
CODE_DIGEST = _code_digest()


class Cache:
    """A folder of JSON entries; ``enabled=False`` (or no folder) makes every lookup a miss."""

    def __init__(self, directory: Path | None = None, enabled: bool = True):
        directory = directory or default_directory()
        self.directory = None if directory is None else Path(directory) / f"v{LAYOUT}"
        self.enabled = enabled and self.directory is not None

    @staticmethod
    def key(kind: str, content: bytes, options: dict) -> str:
        """``KIND-DIGEST``: the kind (one of `MAX_ENTRY_BYTES`) and the sha256 of what the entry depends on."""
        if kind not in MAX_ENTRY_BYTES:
            raise ValueError(f"no cache entries of kind {kind!r}")
        ident = {
            "kind": kind,
            "content": hashlib.sha256(content).hexdigest(),
            "options": options,
            "eectl": __version__,
            "code": CODE_DIGEST,
            "sympy": version("sympy"),
        }
        return f"{kind}-{hashlib.sha256(json.dumps(ident, sort_keys=True).encode()).hexdigest()}"

    def _shard(self, key: str, create: bool = False) -> int:
        """A descriptor of the folder of ``key``'s entry, opened without following a link
        (OSError if the version or the shard folder is a link, or is missing and not ``create``)."""
        if create:
            self.directory.parent.mkdir(parents=True, exist_ok=True)
        fd = os.open(self.directory.parent, os.O_RDONLY | os.O_DIRECTORY)
        try:
            for name in (self.directory.name, key[-64:][:2]):
                if create:
                    try:
                        os.mkdir(name, dir_fd=fd)
                    except FileExistsError:
                        pass
                inner = os.open(name, os.O_RDONLY | os.O_DIRECTORY | os.O_NOFOLLOW, dir_fd=fd)
                os.close(fd)
                fd = inner
            return fd
        except BaseException:
            os.close(fd)
            raise

    def get(self, key: str, schema):
        """The cached value if it validates against ``schema``, else None (a miss)."""
        if not self.enabled:
            return None
        try:
            folder = self._shard(key)
            try:
                data = read_regular_file(f"{key}.json", _limit(key), follow_links=False, dir_fd=folder)
            finally:
                os.close(folder)
            entry = json.loads(data)
        except (OSError, ValueError, RecursionError):
            return None
        if not isinstance(entry, dict) or set(entry) != {"key", "value"} or entry["key"] != key:
            return None
        return entry["value"] if is_valid(entry["value"], schema) else None

    def put(self, key: str, value, durable: bool = True) -> None:
        """Store a value (always written when a folder is known, so that --no-cache refreshes the
        entry), unless it is larger than its kind's cap; an unwritable cache only costs time.

        ``durable=False``, for one of many small entries in a row (the formulas of a page): written
        without the fsync (3.5 ms an entry, most of a put; an entry torn by a crash is only a miss)
        and without the sweep of stale temporaries, which the next durable put makes."""
        if self.directory is None:
            return
        try:
            data = json.dumps({"key": key, "value": value}, separators=(",", ":"), allow_nan=False).encode()
        except ValueError:
            return
        if len(data) > _limit(key):
            return
        try:
            folder = self._shard(key, create=True)
        except OSError:
            return
        try:
            _write(folder, f"{key}.json", data, durable)
        except OSError:
            pass
        finally:
            os.close(folder)
        if durable:
            self._remove_stale_temporaries()

    def _remove_stale_temporaries(self) -> None:
        """Temporaries of runs killed before their rename, in every shard of the cache."""
        try:
            shards = [entry.path for entry in os.scandir(self.directory) if entry.is_dir(follow_symlinks=False)]
        except OSError:
            return
        for shard in shards:
            remove_stale_temporaries(shard)


def _limit(key: str) -> int:
    """The cap of the kind of ``key`` (`Cache.key`)."""
    return MAX_ENTRY_BYTES[key.rpartition("-")[0]]


def _write(folder: int, name: str, data: bytes, durable: bool = True) -> None:
    """Write ``name`` in the folder of descriptor ``folder`` through a temporary and a rename,
    neither following a link; ``durable``: the data reach the disk before the rename."""
    tmp = f".{name}.{secrets.token_hex(8)}.tmp"  # the form `remove_stale_temporaries` removes
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW, 0o666, dir_fd=folder)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            if durable:
                os.fsync(f.fileno())
        os.replace(tmp, name, src_dir_fd=folder, dst_dir_fd=folder)
    except BaseException:
        try:
            os.unlink(tmp, dir_fd=folder)
        except OSError:
            pass
        raise
