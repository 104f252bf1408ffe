"""`eectl robustness`: Monte Carlo over parameter errors on Dask (issue 15, parts 3 and 4)."""

import json
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from eectl.cli import main
from eectl.model.robot import load_robot
from eectl.steering.plant import Plant
from eectl.studies import robustness as R

ROBOTS = Path(__file__).resolve().parent.parent / "robots"
STATES = [(np.array([0.1, 0.2, 0.3]), np.array([0.1, 0.0, 0.2])), (np.array([-0.4, 0.7, 2.1]), np.array([0, 0.3, -1]))]


def test_the_family_of_plants_is_the_robot_file_with_its_parameters_scaled(tmp_path):
    robot = load_robot(ROBOTS / "ppr.toml")
    family = R.family(robot)
    assert family.names == ("mass of q1", "mass of q2", "mass of q3", "inertia of q3", "length of q3")
    text = (ROBOTS / "ppr.toml").read_text()
    scaled = text.replace(
        'link = { mass = 1.0, length = "l", com = "l/2", inertia = "1.0*l**2/12" }',
        'link = { mass = 1.2, length = "0.9*l", com = "0.9*l/2", inertia = "1.1*l**2/12" }',
    )
    assert scaled != text
    (tmp_path / "scaled.toml").write_text(scaled)
    by_file = Plant.of(load_robot(tmp_path / "scaled.toml"), robot)
    F = np.array([0.3, -0.2])
    for q, dq in STATES:
        assert np.allclose(
            family.plant([1, 1, 1.2, 1.1, 0.9]).accelerations(q, dq, F),
            by_file.accelerations(q, dq, F),
            rtol=1e-12,
            atol=1e-12,
        )
        assert np.allclose(
            family.plant(np.ones(5)).accelerations(q, dq, F),
            Plant.of(robot, robot).accelerations(q, dq, F),
            rtol=1e-12,
            atol=1e-12,
        )


def test_factors_are_seeded_per_trial():
    a, b = R.factors(3, 7, 5, 0.1), R.factors(3, 7, 5, 0.1)
    assert np.array_equal(a, b) and np.all((0.9 <= a) & (a <= 1.1))
    assert not np.array_equal(a, R.factors(3, 8, 5, 0.1))


@pytest.fixture(scope="module")
def study():
    """Four trials at +-5 %, re-planned, on an in-process cluster of two workers."""
    return R.robustness(ROBOTS / "ppr.toml", perturb=0.05, trials=4, replan=True, scheduler="inprocess", workers=2)


def test_replanning_reaches_the_tolerance_where_the_open_loop_plan_misses(study):
    assert study["task"]["nominal_error"] < 1e-9
    assert study["open_loop"]["within_tolerance"] == 0.0 and study["open_loop"]["median"] > 1e-3
    assert (
        study["replanned"]["within_tolerance"] == 1.0 and study["replanned"]["worst"] < 6**0.5 * 1e-4
    )  # 6 components within 1e-4
    assert study["replanned"]["cycles"]["max"] <= 20 and study["open_loop"]["failed"] == 0
    assert [r["trial"] for r in study["results"]] == [0, 1, 2, 3]


def test_the_results_do_not_depend_on_the_number_of_workers(study):
    one = R.robustness(ROBOTS / "ppr.toml", perturb=0.05, trials=4, replan=True, scheduler="inprocess", workers=1)
    assert one["results"] == study["results"]
    assert study["results"][2]["factors"] == R.factors(0, 2, 5, 0.05).tolist()


def test_the_cli_writes_robustness_json(tmp_path):
    out = tmp_path / "out"
    result = CliRunner().invoke(
        main,
        [
            "robustness",
            str(ROBOTS / "ppr.toml"),
            "--perturb",
            "0.02",
            "--trials",
            "2",
            "--workers",
            "1",
            "--out",
            str(out),
        ],
    )
    assert result.exit_code == 0, result.output
    doc = json.loads((out / "robustness.json").read_text())
    assert doc["trials"] == 2 and "replanned" not in doc and doc["open_loop"]["median"] > 1e-4
    assert "open loop" in result.output
    assert (out / "robustness.svg").exists() and (out / "robustness.pdf").read_bytes()[:4] == b"%PDF"


@pytest.mark.parametrize(
    "args, named",
    [
        (["--perturb", "0.5"], "--perturb"),
        (["--perturb", "-0.1"], "--perturb"),
        (["--perturb", "0.1", "--trials", "0"], "--trials"),
        (["--perturb", "0.1", "--trials", "1.5"], "--trials"),
        (["--perturb", "0.1", "--scheduler", "tcp://127.0.0.1:9"], "--scheduler"),
    ],
)
def test_bad_robustness_options_are_refused(tmp_path, args, named):
    out = tmp_path / "out"
    result = CliRunner().invoke(main, ["robustness", str(ROBOTS / "ppr.toml"), *args, "--out", str(out)])
    assert result.exit_code == 2, result.output
    lines = [line for line in result.output.splitlines() if line.startswith("eectl: error")]
    assert len(lines) == 1 and named in lines[0] and "Traceback" not in result.output
    assert not out.exists()


def test_an_explicit_model_has_nothing_to_perturb(tmp_path):
    result = CliRunner().invoke(
        main, ["robustness", str(ROBOTS / "ppr_explicit.toml"), "--perturb", "0.1", "--out", str(tmp_path / "out")]
    )
    assert result.exit_code == 2 and "explicit model" in result.output
