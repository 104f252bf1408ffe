"""`eectl sweep`: forms and STLC tests over [parameters] values (issue 15, part 5)."""

import json
import re
from pathlib import Path

import pytest
from click.testing import CliRunner

import eectl
import eectl.errors
from eectl.cli import main
from eectl.model.robot import load_robot
from eectl.studies import sweep as S

ROBOTS = Path(__file__).resolve().parent.parent / "robots"


@pytest.fixture(scope="module")
def prr():
    return S.sweep_model(load_robot(ROBOTS / "prr.toml"), ["I2", "I3"])


def test_quarter_inertias_make_26_hold_where_unit_inertias_do_not(prr):
    """The PRR with q_b = q1: (26) holds off a thin set at I2 = I3 = 1/4, on a thin set only at 1."""
    quarter, unit = S.point(prr, (0.25, 0.25))[0], S.point(prr, (1.0, 1.0))[0]
    assert quarter["passive"] == unit["passive"] == ["q1"]
    assert quarter["condition26"] > 0.9 and quarter["condition26"] + quarter["singular"] > 0.95
    assert unit["condition26"] < 0.1


def test_at_the_files_values_the_sweep_agrees_with_analyze(prr):
    analysis = eectl.analyze(ROBOTS / "prr.toml")
    found = {tuple(p["passive"]): p for p in S.point(prr, (1.0, 1.0))}
    for part in analysis.admissible:
        mine = found[part.passive]
        assert mine["form"] == part.form
        # the same test on a 41-point grid instead of 101: fractions within a few percent
        assert abs(mine["input_change"] - part.stlc_input_change.fraction_holds) < 0.05


@pytest.mark.parametrize(
    "text, parsed",
    [("I2=0.05:2:40", ("I2", 0.05, 2.0, 40)), (" l = 1:1:1 ", ("l", 1.0, 1.0, 1))],
)
def test_param_parses(text, parsed):
    assert S.parse(text) == parsed


def test_the_cli_writes_sweep_json(tmp_path):
    out = tmp_path / "out"
    args = ["sweep", str(ROBOTS / "prr.toml"), "--param", "I2=0.25:1:2", "--param", "I3=0.25:0.25:1"]
    result = CliRunner().invoke(main, [*args, "--scheduler", "inprocess", "--out", str(out)])
    assert result.exit_code == 0, result.output
    doc = json.loads((out / "sweep.json").read_text())
    assert [p["values"] for p in doc["points"]] == [[0.25, 0.25], [1.0, 0.25]]
    assert doc["configuration_grid"]["coordinates"] == ["q2", "q3"]
    assert "(q1)" in result.output
    assert (out / "sweep.svg").exists() and (out / "sweep.pdf").read_bytes()[:4] == b"%PDF"


@pytest.mark.parametrize(
    "params, named",
    [
        (["--param", "X=1:2:3"], "'X' is not in [parameters]"),
        (["--param", "I2=2:1:3"], "LO <= HI"),
        (["--param", "I2=0.1-2"], "NAME=LO:HI:N"),
        (["--param", "I2=1:2:2", "--param", "I2=1:2:2"], "swept twice"),
        ([], "--param"),
    ],
)
def test_bad_params_are_refused(tmp_path, params, named):
    out = tmp_path / "out"
    result = CliRunner().invoke(main, ["sweep", str(ROBOTS / "prr.toml"), *params, "--out", str(out)])
    assert result.exit_code == 2, result.output
    assert named in result.output and "Traceback" not in result.output and not out.exists()


def test_a_parameter_defined_from_a_swept_one_follows_it(tmp_path):
    """PRR: d2 = "l2/2". Swept to l2 = 2, the point equals a file that says l2 = 2 (so d2 = 1), not
    one with l2 = 2 and d2 = 1/2 kept."""
    text = (ROBOTS / "prr.toml").read_text()
    assert 'd2 = "l2/2"' in text and "l2 = 1.0" in text
    follows, kept = tmp_path / "follows.toml", tmp_path / "kept.toml"
    follows.write_text(text.replace("l2 = 1.0", "l2 = 2.0"))
    kept.write_text(text.replace("l2 = 1.0", "l2 = 2.0").replace('d2 = "l2/2"', "d2 = 0.5"))
    swept = S.point(S.sweep_model(load_robot(ROBOTS / "prr.toml"), ["l2"]), (2.0,))
    for file, same in ((follows, True), (kept, False)):
        fixed = S.point(S.sweep_model(load_robot(file), ["I3"]), (1.0,))  # I3 at its file value
        close = all(
            abs(a[k] - b[k]) < 1e-9
            for a, b in zip(swept, fixed)
            for k in ("condition26", "input_change")
            if a.get(k) is not None and b.get(k) is not None
        )
        assert close is same, file.name


@pytest.fixture(scope="module")
def exact_prr():
    """The PRR at I2, I3 in {1/4, 1}, numeric and analysed exactly at every point (one worker thread)."""
    return S.sweep(ROBOTS / "prr.toml", [("I2", 0.25, 1, 2), ("I3", 0.25, 1, 2)], exact=True, scheduler="inprocess")


def test_exact_verdicts_at_quarter_and_unit_inertias(exact_prr):
    """Sect. 4 on the PRR, q_b = q1: (26) holds generically at I2 = I3 = 1/4, inconclusive at 1 (as
    `analyze` of robots/prr.toml and of tests/data/robots/prr_quarter_inertia.toml decide)."""
    by_values = {tuple(p["values"]): {tuple(x["passive"]): x for x in p["partitions"]} for p in exact_prr["points"]}
    assert by_values[(0.25, 0.25)][("q1",)]["exact"]["condition26"] == "holds generically"
    assert by_values[(1.0, 1.0)][("q1",)]["exact"]["condition26"] == "inconclusive"
    quarter = eectl.analyze(ROBOTS.parent / "tests" / "data" / "robots" / "prr_quarter_inertia.toml")
    for part in quarter.partitions:
        exact = by_values[(0.25, 0.25)][part.passive]["exact"]
        assert exact["admissible"] == part.admissible
        if part.admissible:
            assert (exact["form"], exact["condition26"]) == (part.form, part.stlc.verdict)


def test_the_numeric_sweep_agrees_with_the_exact_one_on_admissibility_and_form(exact_prr):
    """At every point: where (5) vanishes identically (q_b = q3 at I3 = 1/4) the grid finds it singular
    everywhere, and elsewhere the numeric form is the exact one."""
    for p in exact_prr["points"]:
        for x in p["partitions"]:
            assert x["admissible"] == x["exact"]["admissible"], (p["values"], x["passive"])
            assert x.get("form") == x["exact"].get("form"), (p["values"], x["passive"])
    assert any(not x["exact"]["admissible"] for p in exact_prr["points"] for x in p["partitions"])


def test_a_link_value_is_swept_as_a_file_with_that_value(tmp_path):
    """PPR: q3.mass = 1.5 gives what a file with link 3's mass 1.5 gives; q3.mass = 1 what ppr.toml does."""
    text = (ROBOTS / "ppr.toml").read_text()
    heavier = tmp_path / "heavier.toml"
    heavier.write_text(text.replace('link = { mass = 1.0, length = "l"', 'link = { mass = 1.5, length = "l"'))
    robot, names = S.with_link_parameters(load_robot(ROBOTS / "ppr.toml"), ["q3.mass"])
    assert names == ("q3_mass",)
    model = S.sweep_model(robot, names)
    for file, mass in ((heavier, 1.5), (ROBOTS / "ppr.toml", 1.0)):
        fixed = S.point(S.sweep_model(load_robot(file), ["l"]), (2.0,))  # l at its file value
        for a, b in zip(S.point(model, (mass,)), fixed):
            assert a["form"] == b["form"]
            for key in ("condition26", "input_change", "singular"):
                assert a[key] == pytest.approx(b[key], abs=1e-12), (file.name, key)


def test_a_link_value_that_does_not_exist_is_refused(tmp_path):
    result = CliRunner().invoke(
        main, ["sweep", str(ROBOTS / "ppr.toml"), "--param", "q9.mass=1:2:2", "--out", str(tmp_path / "out")]
    )
    assert result.exit_code == 2 and "'q9.mass' is not JOINT.FIELD" in result.output
    assert not (tmp_path / "out").exists()


# --- every point a robot file eectl accepts (issue 33) --------------------------------------------


def _refused(tmp_path, robot, *params):
    """The sweep's message, which must come before any computation: nothing derived, nothing written."""
    args = ["sweep", str(robot), *(x for p in params for x in ("--param", p)), "--out", str(tmp_path / "out")]
    result = CliRunner().invoke(main, [*args, "--scheduler", "inprocess"])
    assert result.exit_code == 2 and "Traceback" not in result.output, result.output
    assert "deriving" not in result.stderr and not (tmp_path / "out").exists()
    assert not list((tmp_path / "cache").rglob("sweep-*.json")) if (tmp_path / "cache").exists() else True
    [line] = result.stderr.strip().splitlines()[-1:]
    return line


@pytest.mark.parametrize(
    "param, message",
    [  # bounds as robots/prr.toml's values are checked by eectl.model.robot (masses in [1e-6, 1e6] kg, ...)
        ("q3.mass=-1:1:3", "q3.mass=-1:1:3: q3.mass must be positive, in [1e-06, 1e+06] kg; the range goes down to -1"),
        ("q3.mass=0:1:2", "the range goes down to 0"),
        ("q3.mass=1:2e6:2", "q3.mass must be positive, in [1e-06, 1e+06] kg; the range goes up to 2e+06"),
        ("I3=-1:1:3", "joints[3].link.inertia (I3) must be non-negative, at most 1e+06; the range goes down to -1"),
        (
            "I3=1:1e300:2",
            "joints[3].link.inertia (I3) must be non-negative, at most 1e+06; the range goes up to 1e+300",
        ),
        ("q2.inertia=-0.5:1:4", "q2.inertia must be non-negative"),
        ("l2=1:1e7:2", "joints[2].link.length (l2) must be at most 1e+06 in size"),
        ("q3.com=-2e6:0:2", "q3.com must be at most 1e+06 in size; the range goes down to -2e+06"),
    ],
)
def test_a_range_that_leaves_the_valid_robots_is_refused_naming_the_bound(tmp_path, param, message):
    assert message in _refused(tmp_path, ROBOTS / "prr.toml", param)


def _variant(tmp_path, old, new):
    text = (ROBOTS / "prr.toml").read_text()
    assert old in text
    path = tmp_path / "variant.toml"
    path.write_text(text.replace(old, new))
    return path


def test_a_parameter_is_checked_through_the_expressions_it_enters(tmp_path):
    """inertia = "m3*l3**2/12": m3 and l3 are each fine alone, together out of the bounds."""
    robot = _variant(tmp_path, 'inertia = "I3"', 'inertia = "m3*l3**2/12"')
    line = _refused(tmp_path, robot, "m3=1:2:2", "l3=1:3000:2")  # 2 * 3000**2 / 12 = 1.5e6 > 1e6
    assert "m3=1:2:2, l3=1:3000:2: joints[3].link.inertia = l3**2*m3/12 must be non-negative, at most 1e+06" in line
    assert "it is 1.5e+06 at m3 = 2, l3 = 3000" in line
    line = _refused(tmp_path, robot, "m3=-1:1:3", "l3=1:2:2")  # the mass is checked before the inertia
    assert (
        "m3=-1:1:3: joints[3].link.mass (m3) must be positive, in [1e-06, 1e+06] kg; the range goes down to -1" in line
    )
    # inside the bounds everywhere: computed
    args = ["sweep", str(robot), "--param", "m3=1:2:2", "--param", "l3=1:2:2", "--out", str(tmp_path / "in")]
    result = CliRunner().invoke(main, [*args, "--scheduler", "inprocess"])
    assert result.exit_code == 0, result.output


def test_a_parameter_that_another_follows_is_checked_through_it(tmp_path):
    """d2 = "l2/2" follows l2; a parameter k = sqrt(I2) must stay real, as in a file."""
    robot = _variant(tmp_path, 'd2 = "l2/2"', 'd2 = "l2*1e6"')  # 1e6 at the file's l2 = 1: accepted
    assert "joints[2].link.com = d2" in _refused(tmp_path, robot, "l2=0:2:3")
    robot = _variant(tmp_path, "I3 = 1.0", 'I3 = 1.0\nk = "sqrt(I2)"')
    assert "parameters.k = sqrt(I2) must be a finite real number; it is nan at I2 = -1" in _refused(
        tmp_path, robot, "I2=-1:1:3"
    )


def test_an_explicit_model_stays_positive_definite_at_every_point(tmp_path):
    """robots/ppr_explicit.toml: B = [[a1, 0, -a4 s3], [0, a2, a4 c3], [-a4 s3, a4 c3, a3]] has
    det = a4^2 (a2 s3^2 + a1 c3^2) less than a1 a2 a3, so it is positive definite for every q3 iff
    a4^2 < a3 min(a1, a2) = 2 a3 (a1 = 3, a2 = 2): with a4 = 1, a3 > 1/2; with a3 = 4/3, a4 < 1.63."""
    explicit = ROBOTS / "ppr_explicit.toml"
    line = _refused(tmp_path, explicit, "a3=0.25:1:4")
    assert "a3=0.25:1:4: at a3 = 0.25, explicit.inertia: not positive definite at q = (" in line
    assert "at a4 = 2," in _refused(tmp_path, explicit, "a4=1:2:2")
    S.check_points(load_robot(explicit), ("a3", "a4"), [("a3", 0.6, 1, 3), ("a4", 0, 1, 3)])  # inside


@pytest.mark.parametrize(
    "param, named",
    [
        ("I2=1_0:2:2", "LO and HI must be finite numbers"),  # float() reads "1_0" as 10
        ("I2=\uff11:2:2", "LO and HI must be finite numbers"),  # a fullwidth 1
        ("I2=nan:1:2", "LO and HI must be finite numbers"),
        pytest.param("I2=1:2:" + "9" * 5000, "1 <= N <= 10000", id="N of 5000 digits"),  # int(): 4300 at most
        ("I2=1:2:10001", "1 <= N <= 10000"),
        ("I2=1:2:0", "1 <= N <= 10000"),
    ],
)
def test_bad_numbers_in_a_param_are_refused(param, named):
    with pytest.raises(eectl.errors.OptionError, match=named) as error:
        S.parse(param)
    assert len(str(error.value)) < 200


@pytest.mark.parametrize(
    "params, named",
    [
        ([("I2", float("nan"), 1, 2)], "finite LO <= HI"),
        ([("I2", 0, float("inf"), 2)], "finite LO <= HI"),
        ([("I2", 0, 1, 2.5)], "1 <= N"),
        ([("I2", 0, 1, True)], "1 <= N"),
        ([("I2", "zero", 1, 2)], "finite LO <= HI"),
        ([("I2; rm", 0, 1, 2)], "the name must be"),
        ([("I2", 0, 1)], "expected (name, lo, hi, N)"),
    ],
)
def test_bad_parameter_tuples_are_refused_before_anything(params, named):
    """The Python API's tuples get the checks of the command line's text."""
    with pytest.raises(eectl.errors.OptionError, match=re.escape(named)):
        S.check(params)


def test_three_parameters_are_refused_before_anything_is_derived(tmp_path, monkeypatch):
    """sweep.svg maps one parameter (curves) or two (a plane): a third crashed the figure after the whole
    sweep had been computed (cannot reshape); it is refused up front, nothing written."""
    monkeypatch.setattr(S, "sweep_model", lambda *a, **k: pytest.fail("derived"))
    args = ["sweep", str(ROBOTS / "prr.toml"), "--out", str(tmp_path / "out")]
    args += ["--param", "I2=0.5:1:2", "--param", "I3=0.5:1:2", "--param", "m3=0.5:1:2"]
    result = CliRunner().invoke(main, args)
    assert result.exit_code == 2, result.output
    assert "--param: 3 parameters: at most 2" in result.stderr
    assert not (tmp_path / "out").exists()
