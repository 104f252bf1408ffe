"""Content-addressed cache of expensive results.

An entry is keyed by the sha256 of the robot file's bytes, the options that
change the result, and the versions of eectl and sympy.  Entries are JSON
files written atomically.  Whoever can write the cache folder can plant an
entry, so nothing read back is trusted: an entry counts only if it is a
regular file (not a link, FIFO or device) of bounded size, carries its own key
and validates against the schema of its kind (`eectl.schema`); anything else
is a miss and is rebuilt.  Reading an entry needs neither sympy nor numpy.
"""

from __future__ import annotations

import hashlib
import json
import os
from importlib.metadata import version
from pathlib import Path

from eectl import __version__
from eectl.files import atomic_write_json, read_regular_file, remove_stale_temporaries
from eectl.schema import is_valid

#: Bumped when the layout of cached documents changes.
LAYOUT = 1
#: Largest entry read back, in bytes.
MAX_ENTRY_BYTES = 256_000_000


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


#: Modules that only present results (the terminal, the report's page and its figures): what they
#: compute is never cached, so a change there leaves the cached analyses and plans valid.
PRESENTATION = frozenset({"__main__.py", "cli.py", "text.py", "render.py", "figures.py", "typeset.py"})


def _code_digest(package: Path = Path(__file__).parent) -> str:
    """Digest of eectl's own source, so that a changed derivation never reads stale results."""
    digest = hashlib.sha256()
    for source in sorted(package.rglob("*.py")):
        if source.parent != package or source.name not in PRESENTATION:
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
        ident = {
            "kind": kind,
            "content": hashlib.sha256(content).hexdigest(),
            "options": options,
            "eectl": __version__,
            "code": CODE_DIGEST,
            "sympy": version("sympy"),
        }
        return hashlib.sha256(json.dumps(ident, sort_keys=True).encode()).hexdigest()

    def _path(self, key: str) -> Path:
        return self.directory / key[:2] / f"{key}.json"

    def get(self, key: str, schema):
        """The cached value if it validates against ``schema``, else None (a miss)."""
        if not self.enabled:
            return None
        try:
            entry = json.loads(read_regular_file(self._path(key), MAX_ENTRY_BYTES, follow_links=False))
        except (OSError, ValueError, RecursionError):
            return None
        if not isinstance(entry, dict) or set(entry) != {"key", "value"} or entry["key"] != key:
            return None
        return entry["value"] if is_valid(entry["value"], schema) else None

    def put(self, key: str, value) -> None:
        """Store a value (always written when a folder is known, so that --no-cache refreshes the entry)."""
        if self.directory is None:
            return
        path = self._path(key)
        try:
            atomic_write_json(path, {"key": key, "value": value})
        except (OSError, ValueError):
            pass  # an unwritable cache only costs time
        self._remove_stale_temporaries()

    def _remove_stale_temporaries(self) -> None:
        """Temporaries of runs killed before their rename, in every shard of the cache."""
        try:
            shards = [entry.path for entry in os.scandir(self.directory) if entry.is_dir(follow_symlinks=False)]
        except OSError:
            return
        for shard in shards:
            remove_stale_temporaries(shard)
