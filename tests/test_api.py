"""The Python API: the doctests of the public modules and the manual's session (docs/python-api.md) run here."""

import doctest
import os
import re
from pathlib import Path

import pytest

import eectl
import eectl.store.results
from eectl.errors import OptionError, UnreachableGoalError

ROOT = Path(__file__).resolve().parents[1]
FLAGS = doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE


@pytest.mark.parametrize("module", [eectl, eectl.store.results], ids=lambda m: m.__name__)
def test_the_doctests_of_the_public_modules(module, monkeypatch):
    monkeypatch.chdir(ROOT)  # the examples name robots/ as a user in a checkout would
    failed, tried = doctest.testmod(module, optionflags=FLAGS, extraglobs={"eectl": eectl})
    assert tried >= 3 and failed == 0


@pytest.mark.slow
def test_the_manual_session_from_python(monkeypatch, tmp_path):
    """The manual's page "From Python" holds a doctest session: every line of it is run and checked,
    and it leaves the environment as it found it (the PDF engine of its report needs SOURCE_DATE_EPOCH)."""
    monkeypatch.chdir(ROOT)
    monkeypatch.delenv("SOURCE_DATE_EPOCH", raising=False)
    before = dict(os.environ)
    page = (ROOT / "docs" / "python-api.md").read_text(encoding="utf-8")
    session = "\n".join(re.findall(r"```pycon\n(.*?)```", page, re.S))
    test = doctest.DocTestParser().get_doctest(
        session, {"OUT": str(tmp_path / "report")}, "python-api", "python-api.md", 0
    )
    assert len(test.examples) >= 8
    runner = doctest.DocTestRunner(optionflags=FLAGS)
    runner.run(test)
    assert runner.failures == 0
    assert (tmp_path / "report" / "report.html").is_file()
    assert dict(os.environ) == before


def test_options_are_named_as_python_spells_them():
    with pytest.raises(OptionError, match=r"^cycle_time: must lie in") as caught:
        eectl.steer(ROOT / "robots" / "ppr.toml", cycle_time=5000, cache=False)
    assert caught.value.option == "cycle_time"
    with pytest.raises(OptionError, match=r"^goal: expected numbers"):
        eectl.steer(ROOT / "robots" / "ppr.toml", goal="0,0,0")
    with pytest.raises(OptionError, match=r"^goal: expected 3 values, got 2"):
        eectl.steer(ROOT / "robots" / "ppr.toml", goal=(0, 0))
    with pytest.raises(OptionError, match=r"^passive: expected 1 distinct names"):
        eectl.analyze(ROOT / "robots" / "ppr.toml", passive=("q1", "q2"))
    # the report's studies (Sect. 5), refused before anything is computed
    with pytest.raises(OptionError, match=r"^replan: needs a plant to run on \(give plant\)"):
        eectl.report(ROOT / "robots" / "ppr.toml", replan=True)
    with pytest.raises(OptionError, match=r"^sweep: expected NAME=LO:HI:N"):
        eectl.report(ROOT / "robots" / "ppr.toml", sweep=["l=1:2"])
    with pytest.raises(OptionError, match=r"^robustness: must lie in \[0, 0.5\)"):
        eectl.report(ROOT / "robots" / "ppr.toml", robustness=0.6)
    with pytest.raises(OptionError, match=r"^sweep_exact: needs points to analyse"):
        eectl.report(ROOT / "robots" / "ppr.toml", sweep_exact=True)
    # the hint names the options the same way; the CLI spells them as flags (tests/test_cli_steer.py)
    with pytest.raises(UnreachableGoalError, match=r"try a longer cycle_time or larger max_accel"):
        eectl.steer(ROOT / "robots" / "ppr.toml", goal=(0.0, 3.0, 0.0), max_accel=(0.01, 0.01), cache=False)


def test_steer_shares_the_cache_of_the_command_line(tmp_path):
    from click.testing import CliRunner

    from eectl.cli import main

    result = CliRunner().invoke(
        main,
        [
            "steer",
            str(ROOT / "robots" / "ppr.toml"),
            "--goal",
            "0,0.1,0",
            "--start",
            "0,0.3,0",
            "--out",
            str(tmp_path / "out"),
        ],
    )
    assert result.exit_code == 0, result.output
    s = eectl.steer(ROOT / "robots" / "ppr.toml", goal=[0, 0.1, 0], start=[0, 0.3, 0])
    assert s.timing["cached"] is True  # the same cache entry
    assert s.to_document() == __import__("json").loads((tmp_path / "out" / "steer.json").read_text())
    t = s.trajectory()
    assert t["t"][-1] == pytest.approx(s.total_time) and t["q2"][-1] == pytest.approx(0.1, abs=1e-9)


def test_no_submodule_hides_a_function_of_the_api():
    """Importing every module of the package leaves eectl.load_robot, analyze, steer and report the functions
    (a submodule named like one of them would replace it on import, as eectl/report.py once did)."""
    import importlib
    import pkgutil

    for module in pkgutil.walk_packages(eectl.__path__, "eectl."):
        if module.name != "eectl.__main__":  # runs the command line
            importlib.import_module(module.name)
    for name in eectl.__all__:
        assert callable(getattr(eectl, name)) and getattr(eectl, name).__module__ == "eectl", name
