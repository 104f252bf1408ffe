"""The `eectl` command line: `analyze` output, options, errors, help and the warm-cache path.

Every run happens with the current directory in a temporary folder and ``--out`` pointing
there, so nothing is written into the repository.  Most runs are in-process through click's
``CliRunner``; a fresh interpreter is used where imports matter (the warm-cache path must
not import sympy).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import click
import pytest
import sympy
from click.testing import CliRunner

from eectl.cli import main

ROOT = Path(__file__).resolve().parent.parent
ROBOTS = ROOT / "robots"
PPR = ROBOTS / "ppr.toml"
PPR_EXPLICIT = ROBOTS / "ppr_explicit.toml"

q3 = sympy.Symbol("q3")


def invoke(args, env=None):
    """Run ``eectl ARGS`` in-process; stdout and stderr are kept apart."""
    return CliRunner().invoke(main, [str(a) for a in args], env=env)


def run(args, env=None, cwd=None, **kwargs):
    """Run ``python -m eectl ARGS`` in a fresh interpreter."""
    return subprocess.run(
        [sys.executable, "-m", "eectl", *map(str, args)],
        capture_output=True,
        text=True,
        env=env or os.environ.copy(),
        cwd=cwd,
        timeout=300,
        **kwargs,
    )


def written_files(folder: Path) -> list[Path]:
    """Every regular file under ``folder`` (the cache included)."""
    return sorted(p for p in folder.rglob("*") if p.is_file())


def by_passive(doc) -> dict:
    return {tuple(p["passive"]): p for p in doc["partitions"]}


def factor(entry) -> tuple[sympy.Expr, sympy.Expr]:
    return sympy.sympify(entry["coefficient"]), sympy.sympify(entry["function"])


def same(a, b) -> bool:
    return sympy.simplify(sympy.sympify(a) - sympy.sympify(b)) == 0


@pytest.fixture
def in_tmp(tmp_path, monkeypatch):
    """The current directory is a fresh temporary folder."""
    monkeypatch.chdir(tmp_path)
    return tmp_path


def _analyze_once(tmp_path_factory, robot, *options):
    """Run ``eectl analyze ROBOT --json --out DIR`` once for the module, in a private cwd and cache."""
    base = tmp_path_factory.mktemp(robot.stem)
    out = base / "out"
    with pytest.MonkeyPatch.context() as mp:
        mp.chdir(base)
        result = invoke(
            ["analyze", robot, "--json", "--out", out, *options], env={"EECTL_CACHE_DIR": str(base / "cache")}
        )
    assert result.exit_code == 0, result.output
    return result, out


@pytest.fixture(scope="module")
def ppr_run(tmp_path_factory):
    return _analyze_once(tmp_path_factory, PPR)


@pytest.fixture(scope="module")
def ppr_doc(ppr_run):
    return json.loads(ppr_run[0].stdout)


@pytest.fixture(scope="module")
def explicit_symbolic_doc(tmp_path_factory):
    result, _ = _analyze_once(tmp_path_factory, PPR_EXPLICIT, "--symbolic")
    return json.loads(result.stdout)


# --- eectl analyze robots/ppr.toml --json ------------------------------------------------------


def test_analyze_json_header(ppr_doc):
    assert ppr_doc["robot"] == "PPR"
    assert ppr_doc["n"] == 3
    assert ppr_doc["m"] == 2
    assert ppr_doc["coordinates"] == ["q1", "q2", "q3"]
    assert ppr_doc["velocities"] == ["dq1", "dq2", "dq3"]
    assert ppr_doc["options"] == {"grid": 101, "passive": None, "symbolic": False}
    for name in ("B", "c", "e", "J"):
        assert isinstance(ppr_doc[name]["str"], list) and isinstance(ppr_doc[name]["latex"], str)


def test_analyze_json_partitions(ppr_doc):
    partitions = ppr_doc["partitions"]
    assert len(partitions) == 3
    assert [p["passive"] for p in partitions] == [["q1"], ["q2"], ["q3"]]
    assert [p["active"] for p in partitions] == [["q2", "q3"], ["q1", "q3"], ["q1", "q2"]]
    assert [p["form"] for p in partitions] == ["caplygin", "caplygin", "general"]
    for p in partitions:
        assert p["admissible"] is True
        assert p["brockett"]["necessary_condition_holds"] is False
    parts = by_passive(ppr_doc)
    assert parts["q1",]["stlc"]["verdict"] == "holds"
    assert parts["q2",]["stlc"]["verdict"] == "holds"


def test_analyze_json_equals_the_written_file(ppr_run):
    result, out = ppr_run
    text = (out / "analysis.json").read_text()
    assert json.loads(text) == json.loads(result.stdout)
    # The same text, up to the newline click.echo adds after dumps_json's own.
    assert result.stdout.rstrip("\n") == text.rstrip("\n")
    assert text.endswith("}\n")


def test_analyze_progress_goes_to_stderr(ppr_run):
    result, _ = ppr_run
    assert "deriving" in result.stderr
    assert "eectl:" not in result.stdout


def test_analyze_table_without_json(in_tmp):
    result = invoke(["analyze", PPR, "--passive", "q2", "--out", in_tmp / "out"])
    assert result.exit_code == 0, result.output
    assert result.stdout.startswith("PPR:")
    assert "q_b = (q2)" in result.stdout
    assert json.loads((in_tmp / "out" / "analysis.json").read_text())["robot"] == "PPR"


def test_default_output_folder(in_tmp):
    result = invoke(["analyze", PPR, "--passive", "q2"])
    assert result.exit_code == 0, result.output
    written = in_tmp / "reports" / "ppr" / "analysis.json"
    assert written.is_file()
    assert json.loads(written.read_text())["robot"] == "PPR"
    assert [p.relative_to(in_tmp).parts[0] for p in written_files(in_tmp)] == ["cache", "reports"]


# --- --passive ---------------------------------------------------------------------------------


def test_passive_gives_one_partition(in_tmp):
    result = invoke(["analyze", PPR, "--passive", "q2", "--json", "--out", in_tmp / "out"])
    assert result.exit_code == 0, result.output
    doc = json.loads(result.stdout)
    assert [p["passive"] for p in doc["partitions"]] == [["q2"]]
    assert doc["partitions"][0]["active"] == ["q1", "q3"]
    assert doc["options"]["passive"] == ["q2"]


def _assert_refused(result, root: Path, word: str):
    assert result.exit_code == 2, result.output
    assert isinstance(result.exception, SystemExit)  # not an unhandled exception
    assert "Traceback" not in result.output
    errors = [line for line in result.stderr.splitlines() if "error" in line.lower()]
    assert len(errors) == 1, result.stderr
    assert word in errors[0]
    assert result.stdout == ""
    assert written_files(root) == []


@pytest.mark.parametrize("passive", ["q9", "q1,q2"])
def test_bad_passive_is_refused(in_tmp, passive):
    result = invoke(["analyze", PPR, "--passive", passive, "--out", in_tmp / "out"])
    _assert_refused(result, in_tmp, "--passive")
    assert result.stderr.strip().splitlines()[-1].startswith("eectl: error: --passive")


def test_repeated_passive_name_is_refused(in_tmp):
    result = invoke(["analyze", PPR, "--passive", "q1,q1", "--out", in_tmp / "out"])
    _assert_refused(result, in_tmp, "--passive")


def test_bad_passive_is_refused_before_any_computation(in_tmp):
    result = invoke(["analyze", PPR, "--passive", "q9", "--out", in_tmp / "out"])
    assert result.exit_code == 2
    assert "deriving" not in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1


def test_empty_passive_is_a_usage_error(in_tmp):
    result = invoke(["analyze", PPR, "--passive", ",", "--out", in_tmp / "out"])
    assert result.exit_code == 2
    assert "--passive" in result.stderr
    assert written_files(in_tmp) == []


# --- --grid ------------------------------------------------------------------------------------


@pytest.mark.parametrize("grid", ["-3", "1", "abc"])
def test_bad_grid_is_a_usage_error(in_tmp, grid):
    result = invoke(["analyze", PPR, "--grid", grid, "--out", in_tmp / "out"])
    assert result.exit_code == 2, result.output
    assert isinstance(result.exception, SystemExit)
    assert result.stderr.startswith("eectl: error: ")
    assert len(result.stderr.strip().splitlines()) == 1
    assert "--grid" in result.stderr
    assert "eectl analyze --help" in result.stderr
    assert result.stdout == ""
    assert written_files(in_tmp) == []


# --- --out -------------------------------------------------------------------------------------


def test_out_that_is_a_file_is_a_usage_error(in_tmp):
    (in_tmp / "afile").write_text("x")
    result = invoke(["analyze", PPR, "--passive", "q2", "--out", in_tmp / "afile"])
    assert result.exit_code == 2
    assert "--out" in result.stderr
    assert (in_tmp / "afile").read_text() == "x"


def test_unwritable_out_is_reported_without_traceback(in_tmp):
    (in_tmp / "afile").write_text("x")
    result = invoke(["analyze", PPR, "--passive", "q2", "--out", in_tmp / "afile" / "sub"])
    assert result.exit_code == 2, result.output
    assert isinstance(result.exception, SystemExit)
    assert "afile" in result.stderr


# --- G~ factors: the paper's eqs. (20)-(21) ----------------------------------------------------


# (passive, column of G~, coefficient as printed in the paper, function of q3)
SYMBOLIC_FACTORS = [
    ("q2", 0, "(a4 - a1*l)/(a4 - a2*l)", sympy.tan(q3)),  # alpha1
    ("q2", 1, "(a4*l - a3)/(a4 - a2*l)", 1 / sympy.cos(q3)),  # beta1
    ("q1", 0, "(a4 - a2*l)/(a4 - a1*l)", 1 / sympy.tan(q3)),  # alpha2
    ("q1", 1, "(a3 - a4*l)/(a4 - a1*l)", 1 / sympy.sin(q3)),  # beta2
]


@pytest.mark.parametrize("passive, column, coefficient, function", SYMBOLIC_FACTORS)
def test_symbolic_G_tilde_factors(explicit_symbolic_doc, passive, column, coefficient, function):
    """With --symbolic the PPR of Sect. 3.2 shows alpha1, beta1 (eq. 20) and alpha2, beta2 (eq. 21)."""
    part = by_passive(explicit_symbolic_doc)[passive,]
    assert part["form"] == "caplygin"
    entry = part["G_tilde_factors"][0][column]
    c, f = factor(entry)
    assert same(c, coefficient)
    assert same(f, function)
    assert q3 not in c.free_symbols
    assert f.free_symbols == {q3}
    # The factorization is of the printed G~ entry.
    assert same(part["G_tilde"][0][column], c * f)


def test_symbolic_keeps_the_parameters(explicit_symbolic_doc):
    assert explicit_symbolic_doc["options"]["symbolic"] is True
    names = {"a1", "a2", "a3", "a4", "l"}
    assert set(explicit_symbolic_doc["parameters"]) == names
    symbols = set().union(
        *(sympy.sympify(x).free_symbols for x in explicit_symbolic_doc["partitions"][0]["G_tilde"][0])
    )
    assert {s.name for s in symbols} >= {"a1", "a2", "a4", "l"}


# (passive, column, the product coefficient * function with a1=3, a2=2, a3=4/3, a4=1, l=2)
NUMERIC_FACTORS = [
    ("q2", 0, sympy.Rational(5, 3) * sympy.tan(q3)),
    ("q2", 1, sympy.Rational(-2, 9) / sympy.cos(q3)),
    ("q1", 0, sympy.Rational(3, 5) / sympy.tan(q3)),
    ("q1", 1, sympy.Rational(2, 15) / sympy.sin(q3)),
]


@pytest.mark.parametrize("passive, column, expected", NUMERIC_FACTORS)
def test_numeric_G_tilde_factors(ppr_doc, passive, column, expected):
    """Sect. 3.2, eqs. (20)-(21): alpha1 = 5/3, beta1 = -2/9, alpha2 = 3/5, beta2 = 2/15.

    The values of Sect. 6.1 (a1 = 3, a2 = 2, a3 = 4/3, a4 = 1, l = 2) make the coefficients
    exact rationals; the function part may absorb a sign, so the product is compared.
    """
    part = by_passive(ppr_doc)[passive,]
    c, f = factor(part["G_tilde_factors"][0][column])
    assert c.is_Rational
    assert same(c * f, expected)
    assert same(part["G_tilde"][0][column], expected)


@pytest.mark.parametrize("passive, column, coefficient, function", SYMBOLIC_FACTORS)
def test_symbolic_and_numeric_factors_agree(explicit_symbolic_doc, ppr_doc, passive, column, coefficient, function):
    """The explicit model with symbols, evaluated at Sect. 6.1's values, is the chain model's G~."""
    values = {sympy.Symbol(k): sympy.Rational(v) for k, v in explicit_symbolic_doc["parameters"].items()}
    symbolic = sympy.sympify(by_passive(explicit_symbolic_doc)[passive,]["G_tilde"][0][column]).xreplace(values)
    numeric = sympy.sympify(by_passive(ppr_doc)[passive,]["G_tilde"][0][column])
    assert same(symbolic, numeric)


# --- the warm-cache path -----------------------------------------------------------------------

WARM_SCRIPT = """\
import sys
from eectl.cli import main

sys.argv = ["eectl", "analyze", sys.argv[1], "--out", sys.argv[2]]
try:
    main()
except SystemExit as e:
    assert e.code in (0, None), e.code
assert "sympy" not in sys.modules, "sympy imported"
assert "numpy" not in sys.modules, "numpy imported"
"""


def test_warm_cache_imports_no_sympy(tmp_path):
    env = {**os.environ, "EECTL_CACHE_DIR": str(tmp_path / "cache")}

    cold = run(["analyze", PPR, "--out", tmp_path / "cold"], env=env, cwd=tmp_path)
    assert cold.returncode == 0, cold.stderr
    assert "deriving" in cold.stderr

    warm = subprocess.run(
        [sys.executable, "-c", WARM_SCRIPT, str(PPR), str(tmp_path / "warm")],
        capture_output=True,
        text=True,
        env=env,
        cwd=tmp_path,
        timeout=300,
    )
    assert warm.returncode == 0, warm.stderr
    assert "cache" in warm.stderr
    assert "deriving" not in warm.stderr
    assert (tmp_path / "warm" / "analysis.json").read_bytes() == (tmp_path / "cold" / "analysis.json").read_bytes()

    fresh = run(["analyze", PPR, "--no-cache", "--out", tmp_path / "fresh"], env=env, cwd=tmp_path)
    assert fresh.returncode == 0, fresh.stderr
    assert "deriving" in fresh.stderr
    assert "read from the cache" not in fresh.stderr
    assert (tmp_path / "fresh" / "analysis.json").read_bytes() == (tmp_path / "cold" / "analysis.json").read_bytes()


# --- help --------------------------------------------------------------------------------------


def test_main_help():
    result = invoke(["--help"])
    assert result.exit_code == 0
    assert "Usage:" in result.stdout
    assert main.help and main.help.strip()
    for name in main.commands:
        assert name in result.stdout


def test_analyze_help():
    result = invoke(["analyze", "--help"])
    assert result.exit_code == 0
    for option in ("--passive", "--grid", "--symbolic", "--out", "--no-cache", "--json"):
        assert option in result.stdout


@pytest.mark.parametrize("name", sorted(main.commands))
def test_every_command_has_help(name):
    command = main.commands[name]
    assert command.help and command.help.strip()
    result = invoke([name, "--help"])
    assert result.exit_code == 0
    assert command.help.split()[0] in result.stdout
    for param in command.params:
        if isinstance(param, click.Option):
            assert param.help and param.help.strip(), f"{name} {param.opts} has no help"


def test_help_in_a_fresh_interpreter(tmp_path):
    result = run(["--help"], cwd=tmp_path)
    assert result.returncode == 0
    assert "analyze" in result.stdout
    assert written_files(tmp_path) == []


def test_version():
    result = invoke(["--version"])
    assert result.exit_code == 0
    assert "eectl" in result.stdout


# --- a missing robot file ----------------------------------------------------------------------


def test_missing_robot_file(in_tmp):
    result = invoke(["analyze", "missing.toml"])
    assert result.exit_code == 2, result.output
    assert isinstance(result.exception, SystemExit)
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1
    assert "missing.toml" in lines[0]
    assert "Traceback" not in result.output
    assert written_files(in_tmp) == []


# --- one line for every failure (issue 9) ------------------------------------------------------


def test_empty_out_is_refused(in_tmp):
    result = invoke(["analyze", PPR, "--out", ""])
    assert result.exit_code == 2
    assert "--out" in result.stderr and len(result.stderr.strip().splitlines()) == 1
    assert written_files(in_tmp) == []


def test_an_unwritable_out_is_refused_before_computing(in_tmp):
    (in_tmp / "afile").write_text("x")
    result = invoke(["analyze", PPR, "--no-cache", "--out", in_tmp / "afile" / "sub"])
    assert result.exit_code == 2
    assert "deriving" not in result.stderr  # checked before any work
    assert result.stderr.strip().splitlines() == [f"eectl: error: --out: {in_tmp / 'afile'} is not a folder"]


def test_the_time_limit_ends_a_computation_with_its_step(in_tmp):
    result = invoke(["analyze", ROBOTS / "prr.toml", "--no-cache", "--time-limit", "0.2", "--out", in_tmp / "out"])
    assert result.exit_code == 1, result.output
    last = result.stderr.strip().splitlines()[-1]
    assert last.startswith("eectl: error: the time limit of 0.2 s was reached (at: ")
    assert "--time-limit" in last
    assert not (in_tmp / "out").exists()


@pytest.mark.parametrize("value", ["0", "-1", "nan", "inf", "abc"])
def test_a_bad_time_limit_is_a_usage_error(in_tmp, value):
    result = invoke(["analyze", PPR, "--time-limit", value])
    assert result.exit_code == 2 and "--time-limit" in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1


def test_no_home_directory_means_no_cache(in_tmp, monkeypatch):
    """HOME unset and a uid without a passwd entry: every command still runs, uncached."""

    def no_home(cls):
        raise RuntimeError("Could not determine home directory.")

    monkeypatch.delenv("EECTL_CACHE_DIR")
    monkeypatch.delenv("XDG_CACHE_HOME", raising=False)
    monkeypatch.setattr(Path, "home", classmethod(no_home))
    for extra in ([], ["--no-cache"]):
        result = invoke(["analyze", PPR, "--passive", "q2", "--out", in_tmp / "out", *extra])
        assert result.exit_code == 0, result.output
        assert "deriving" in result.stderr
    assert [p.name for p in written_files(in_tmp)] == ["analysis.json"]


def test_an_internal_error_is_one_line(in_tmp, monkeypatch):
    import eectl.pipeline

    def broken(*args, **kwargs):
        raise TypeError("something eectl did not foresee")

    monkeypatch.setattr(eectl.pipeline, "cached_analysis", broken)
    result = invoke(["analyze", PPR])
    assert result.exit_code == 1
    assert result.stderr.strip().splitlines() == [
        "eectl: error: internal error (TypeError: something eectl did not foresee); EECTL_DEBUG=1 shows the traceback"
    ]


@pytest.mark.parametrize("args", [["--bogus"], ["analyse", PPR], ["analyze"], ["steer", PPR, "--grid", "3"]])
def test_usage_errors_are_one_line(in_tmp, args):
    result = invoke(args)
    assert result.exit_code == 2
    [line] = result.stderr.strip().splitlines()
    assert line.startswith("eectl: error: ") and "--help" in line
