"""The Python API and the typed result layer (issue 11, parts 1-2, in part)."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

import eectl
from eectl.errors import BadInputError, RobotFileError
from eectl.store.results import Analysis

ROOT = Path(__file__).resolve().parents[1]


def test_the_notebook_calls_of_the_issue():
    a = eectl.analyze(ROOT / "robots" / "ppr.toml", grid=21)
    assert (a.robot, a.n, a.m, a.coordinates) == ("PPR", 3, 2, ("q1", "q2", "q3"))
    assert a.partition("q2").form == a.partition("q1").form == "caplygin"  # (20)-(21), Sect. 3.2
    assert a.partition("q2").stlc.verdict == "holds"  # Sect. 4.2
    assert a.partition("q2").singular_set == "cos(q3) = 0"
    assert a.partition("q3").brockett_holds is False
    prr = eectl.analyze(ROOT / "robots" / "prr.toml", grid=21, passive="q1")
    (p,) = prr.partitions
    assert (p.form, p.stlc.verdict, p.stlc_input_change.verdict) == ("triangular", "inconclusive", "holds on part")
    with pytest.raises(KeyError, match=r"no partition with q_b = \(q2\); the analysis has \(q1\)"):
        prr.partition("q2")


def test_the_document_round_trips_unchanged_and_the_result_is_immutable():
    a = eectl.analyze(ROOT / "robots" / "prr.toml", grid=21)
    doc = a.to_document()
    assert Analysis.from_document(doc) == a and Analysis.from_document(doc).to_document() == doc
    assert json.loads(json.dumps(doc)) == doc
    with pytest.raises(TypeError):
        a.document["robot"] = "x"
    with pytest.raises(AttributeError):
        a.partitions[0].form = "general"


def test_a_notebook_shows_a_table():
    shown = eectl.analyze(ROOT / "robots" / "ppr.toml", grid=21)._repr_html_()
    assert shown.count("<tr>") == 4 and "caplygin" in shown and "sin(q3) = 0" in shown


def test_bad_input_raises_the_errors_the_cli_maps_to_exit_2(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('name = "x"\nplane = "diagonal"\n')
    with pytest.raises(RobotFileError, match=r"bad.toml: joints: missing"):
        eectl.analyze(bad)
    with pytest.raises(BadInputError, match="grid"):
        eectl.analyze(ROOT / "robots" / "ppr.toml", grid=1)
    with pytest.raises(BadInputError, match="q9"):
        eectl.analyze(ROOT / "robots" / "ppr.toml", passive="q9")


def test_a_cached_analysis_needs_neither_sympy_nor_numpy(tmp_path):
    env = {**os.environ, "EECTL_CACHE_DIR": str(tmp_path / "cache")}
    code = (
        "import sys, eectl; a = eectl.analyze(sys.argv[1], grid=21); "
        "print(a.partition('q2').form, 'sympy' in sys.modules, 'numpy' in sys.modules)"
    )
    first = subprocess.run(
        [sys.executable, "-c", code, str(ROOT / "robots" / "ppr.toml")],
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    again = subprocess.run(
        [sys.executable, "-c", code, str(ROOT / "robots" / "ppr.toml")],
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert first.stdout.split() == ["caplygin", "True", "True"], first.stderr
    assert again.stdout.split() == ["caplygin", "False", "False"], again.stderr
