"""Content-addressed cache of expensive results.

An entry is keyed by the sha256 of the robot file's bytes, the options that
change the result, and the versions of eectl and sympy.  Entries are JSON
files written atomically; one that cannot be read or does not carry its own
key is a miss and is rebuilt.  Reading an entry needs neither sympy nor numpy.
"""

from __future__ import annotations

import hashlib
import json
import os
from importlib.metadata import version
from pathlib import Path

from eectl import __version__
from eectl.files import atomic_write_json

#: Bumped when the layout of cached documents changes.
LAYOUT = 1


def default_directory() -> Path:
    """``$EECTL_CACHE_DIR``, else ``$XDG_CACHE_HOME/eectl``, else ``~/.cache/eectl``."""
    if os.environ.get("EECTL_CACHE_DIR"):
        return Path(os.environ["EECTL_CACHE_DIR"])
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "eectl"


def _code_digest() -> str:
    """Digest of eectl's own source, so that a changed derivation never reads stale results."""
    digest = hashlib.sha256()
    for source in sorted(Path(__file__).parent.rglob("*.py")):
        digest.update(source.read_bytes())
    return digest.hexdigest()


class Cache:
    """A folder of JSON entries; ``enabled=False`` makes every lookup a miss."""

    def __init__(self, directory: Path | None = None, enabled: bool = True):
        self.directory = (directory or default_directory()) / f"v{LAYOUT}"
        self.enabled = enabled

    @staticmethod
    def key(kind: str, content: bytes, options: dict) -> str:
        ident = {
            "kind": kind,
            "content": hashlib.sha256(content).hexdigest(),
            "options": options,
            "eectl": __version__,
            "code": _code_digest(),
            "sympy": version("sympy"),
        }
        return hashlib.sha256(json.dumps(ident, sort_keys=True).encode()).hexdigest()

    def _path(self, key: str) -> Path:
        return self.directory / key[:2] / f"{key}.json"

    def get(self, key: str):
        """The cached value, or None on a miss (absent, truncated or corrupt entry)."""
        if not self.enabled:
            return None
        try:
            entry = json.loads(self._path(key).read_text())
        except (OSError, ValueError):
            return None
        if not isinstance(entry, dict) or entry.get("key") != key or "value" not in entry:
            return None
        return entry["value"]

    def put(self, key: str, value) -> None:
        """Store a value (always written, so that --no-cache refreshes the entry)."""
        try:
            atomic_write_json(self._path(key), {"key": key, "value": value})
        except OSError:
            pass  # an unwritable cache only costs time
