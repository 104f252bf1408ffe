"""`eectl sweep`: forms and STLC tests over [parameters] values (issue 15, part 5)."""

import json
from pathlib import Path

import pytest
from click.testing import CliRunner

import eectl
from eectl import sweep as S
from eectl.cli import main
from eectl.robot import load_robot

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
