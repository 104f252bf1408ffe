#!/usr/bin/env python3
"""Fail when a regenerated reports/*/analysis.json or steer.json drifts from the committed one.

For every committed ``reports/<name>/{analysis,steer}.json`` (``git show HEAD:...``)
the regenerated file in the working tree must have the same structure, equal
strings and booleans, and numbers within a relative tolerance of 1e-6 and an
absolute one of 1e-9 (``|a - b| <= max(1e-9, 1e-6 * max(|a|, |b|))``).
Excluded: ``timing`` (seconds spent) and ``robot_file`` (the path as given).
A report that is new (not in HEAD) is reported and accepted.

Usage: python .ci/compare_reports.py [reports]
"""

import json
import math
import subprocess
import sys
from pathlib import Path

REL, ABS = 1e-6, 1e-9
EXCLUDED = {"timing", "robot_file"}
DOCUMENTS = ("analysis.json", "steer.json")


def committed(path: Path):
    done = subprocess.run(["git", "show", f"HEAD:{path.as_posix()}"], capture_output=True, text=True)
    return json.loads(done.stdout) if done.returncode == 0 else None


def differences(old, new, where="$"):
    if isinstance(old, dict) and isinstance(new, dict):
        for key in sorted(set(old) | set(new)):
            if key in EXCLUDED:
                continue
            if key not in old or key not in new:
                yield f"{where}.{key}: {'added' if key in new else 'removed'}"
            else:
                yield from differences(old[key], new[key], f"{where}.{key}")
    elif isinstance(old, list) and isinstance(new, list):
        if len(old) != len(new):
            yield f"{where}: length {len(old)} -> {len(new)}"
        else:
            for i, (a, b) in enumerate(zip(old, new)):
                yield from differences(a, b, f"{where}[{i}]")
    elif (
        isinstance(old, bool)
        or isinstance(new, bool)
        or not (isinstance(old, (int, float)) and isinstance(new, (int, float)))
    ):
        if old != new:
            yield f"{where}: {old!r} -> {new!r}"
    elif not math.isclose(old, new, rel_tol=REL, abs_tol=ABS):
        yield f"{where}: {old!r} -> {new!r} (beyond rel {REL:g} / abs {ABS:g})"


def _typed(path: Path) -> dict:
    """The regenerated document, read through eectl's typed result layer (`eectl.store.results`), the one
    place that knows the layout: a document it cannot read fails here, before any number is compared."""
    from eectl.store.results import Analysis, SteerResult

    doc = json.loads(path.read_text())
    if path.name == "analysis.json":
        return Analysis.from_document(doc).to_document()
    return SteerResult.from_document(doc, (path.parent / "trajectory.csv").read_text()).to_document()


def main(folder="reports") -> int:
    failed = False
    for path in sorted(Path(folder).glob("*/*.json")):
        if path.name not in DOCUMENTS:
            continue
        old = committed(path)
        if old is None:
            print(f"{path}: new (not committed yet)")
            continue
        new = _typed(path)
        found = list(differences(old, new))
        for line in found[:20]:
            print(f"{path}: {line}")
        if len(found) > 20:
            print(f"{path}: ... {len(found) - 20} more")
        failed |= bool(found)
    for name in DOCUMENTS:  # a committed report that was not regenerated is a drift too
        done = subprocess.run(["git", "ls-files", f"{folder}/*/{name}"], capture_output=True, text=True)
        for line in done.stdout.split():
            if not Path(line).exists():
                print(f"{line}: committed but not regenerated")
                failed = True
    print("reports: " + ("DRIFT from the committed results" if failed else "no drift beyond the tolerance"))
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main(*sys.argv[1:]))
