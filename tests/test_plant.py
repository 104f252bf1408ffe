"""The plan run on a plant apart from its model (`--plant`, `--noise`, `--hold`; issue 15, part 1)."""

import json
import re
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from scipy.integrate import solve_ivp

import eectl
from eectl.cli import main
from eectl.model.robot import load_robot
from eectl.steering.plant import Plant
from eectl.steering.simulation import _held

ROBOTS = Path(__file__).resolve().parent.parent / "robots"


def perturbed(tmp_path, masses=(1.03, 0.97, 1.04), inertia=1.05, name="plant.toml"):
    """The PPR of Sect. 6.1 with its masses and link-3 inertia off by a few percent."""
    text = (ROBOTS / "ppr.toml").read_text()
    values = iter(masses)
    text = re.sub(r"mass = 1\.0", lambda m: f"mass = {next(values)}", text)
    text = text.replace('inertia = "1.0*l**2/12"', f'inertia = "{inertia}*l**2/12"')
    path = tmp_path / name
    path.write_text(text)
    return path


def test_a_plant_equal_to_the_model_reaches_the_goal_as_the_verification_does(tmp_path):
    copy = tmp_path / "same.toml"
    copy.write_bytes((ROBOTS / "ppr.toml").read_bytes())
    s = eectl.steer(ROBOTS / "ppr.toml", plant=copy)
    assert s.final_error < 1e-9
    assert s.execution.plant["robot"] == "PPR"
    assert not s.execution.sampled
    assert abs(s.execution.final_error - s.final_error) < 1e-9
    columns = s.trajectory()
    assert columns["t"][-1] == s.total_time  # the CSV is the run on the plant, to its end
    assert np.allclose([columns[x][-1] for x in s.coordinates], s.execution.final_q, atol=1e-12)


def test_parameter_errors_of_a_few_percent_make_the_open_loop_plan_miss(tmp_path):
    """Issue 15: +-5 % plants end about 0.03 from the goal (median of 20); this one is within that spread."""
    s = eectl.steer(ROBOTS / "ppr.toml", plant=perturbed(tmp_path))
    assert s.final_error < 1e-9  # the plan itself is exact on its model
    assert 1e-3 < s.execution.final_error < 0.2
    # the plant's own dynamics moved it: its F differs from the model's run along the same plan
    nominal = eectl.steer(ROBOTS / "ppr.toml")
    assert not np.allclose(s.trajectory()["Fx"], nominal.trajectory()["Fx"], atol=1e-6)


def test_the_held_force_is_integrated_as_an_adaptive_integrator_does():
    robot = load_robot(ROBOTS / "ppr.toml")
    plant = Plant.of(robot, robot)
    x0 = np.array([0.1, 0.4, 0.3, 0.02, -0.05, 0.4])
    F = np.array([0.3, -0.2])
    rhs = lambda t, y: np.concatenate([y[3:], plant.accelerations(y[:3], y[3:], F)])  # noqa: E731
    exact = solve_ivp(rhs, (0, 0.01), x0, method="DOP853", rtol=1e-13, atol=1e-13).y[:, -1]
    assert np.abs(_held(plant, F, x0, 0.01) - exact).max() < 1e-11


def test_a_sampled_controller_misses_by_an_amount_of_the_order_of_its_period(tmp_path):
    """F held over dt (zero-order hold) perturbs the motion by O(dt): halving dt halves the miss."""
    coarse = eectl.steer(ROBOTS / "ppr.toml", hold=True, dt=0.02)
    fine = eectl.steer(ROBOTS / "ppr.toml", hold=True, dt=0.01)
    assert coarse.execution.sampled and coarse.execution.plant is None
    assert 1e-4 < fine.execution.final_error < coarse.execution.final_error
    assert 1.7 < coarse.execution.final_error / fine.execution.final_error < 2.3


def test_measurement_noise_is_seeded(tmp_path):
    a = eectl.steer(ROBOTS / "ppr.toml", noise=1e-3, seed=7, dt=0.02)
    b = eectl.steer(ROBOTS / "ppr.toml", noise=1e-3, seed=7, dt=0.02, cache=False)
    c = eectl.steer(ROBOTS / "ppr.toml", noise=1e-3, seed=8, dt=0.02)
    assert a.trajectory_csv == b.trajectory_csv
    assert a.execution.sampled and a.execution.noise == 1e-3
    assert a.execution.final_q != c.execution.final_q


def test_the_cache_follows_the_plant_file_content(tmp_path):
    plant = perturbed(tmp_path)
    first = eectl.steer(ROBOTS / "ppr.toml", plant=plant).execution.final_error
    perturbed(tmp_path, masses=(1.1, 0.9, 1.1), inertia=1.2)  # the same path, other parameters
    second = eectl.steer(ROBOTS / "ppr.toml", plant=plant).execution.final_error
    assert second != first


def test_the_cli_writes_the_run_on_the_plant(tmp_path):
    out = tmp_path / "out"
    result = CliRunner().invoke(
        main, ["steer", str(ROBOTS / "ppr.toml"), "--plant", str(perturbed(tmp_path)), "--out", str(out), "--json"]
    )
    assert result.exit_code == 0, result.output
    doc = json.loads((out / "steer.json").read_text())
    assert doc["execution"]["final_error"] > 1e-3 and doc["final_error"] < 1e-9
    assert str(tmp_path) not in (out / "steer.json").read_text()  # the plant by name and hash, no path


@pytest.mark.parametrize(
    "args, named",
    [
        (["--plant", str(ROBOTS / "prr.toml")], "--plant"),  # the same coordinate names, other joints
        (["--plant", str(ROBOTS / "ppr_explicit.toml")], "--plant"),  # an explicit model for a chain
        (["--plant", "missing.toml"], "missing.toml"),
        (["--noise", "-1"], "--noise"),
        (["--noise", "nan"], "--noise"),
        (["--seed", "-3"], "--seed"),
    ],
)
def test_bad_execution_options_are_refused_before_anything_is_written(tmp_path, args, named):
    out = tmp_path / "out"
    result = CliRunner().invoke(main, ["steer", str(ROBOTS / "ppr.toml"), *args, "--out", str(out)])
    assert result.exit_code == 2, result.output
    lines = [line for line in result.output.splitlines() if line.startswith("eectl: error")]
    assert len(lines) == 1 and named in lines[0]
    assert "Traceback" not in result.output
    assert not out.exists()


def test_replanning_brings_a_perturbed_plant_within_the_tolerance(tmp_path):
    """Each re-plan asks for the change still missing: the miss contracts cycle by cycle."""
    s = eectl.steer(ROBOTS / "ppr.toml", plant=perturbed(tmp_path), replan=True)
    replan = s.execution.replan
    assert replan.reached and replan.stopped is None
    assert replan.history[-1].largest_measured <= 1e-4
    after_cycles = [h.error for h in replan.history if h.after == "cycle"]
    # a 3-5 % plant misses each asked change by a few percent of it (README): a cycle removes well over
    # 40 % of the error even counting the drift of the phase-1 corrections between cycles
    assert len(after_cycles) >= 2 and all(b < 0.6 * a for a, b in zip(after_cycles, after_cycles[1:]))
    assert s.execution.final_error < 6**0.5 * 1e-4  # the norm over 6 components, each within 1e-4
    assert replan.open_loop_error > 1e-3  # the same plant without re-planning
    t = s.trajectory()["t"]
    assert t[-1] == pytest.approx(replan.history[-1].t) and np.all(np.diff(t) > 0)


def test_replanning_that_runs_out_of_cycles_writes_its_files_and_exits_1(tmp_path):
    out = tmp_path / "out"
    plant = perturbed(tmp_path, masses=(1.2, 0.8, 1.2), inertia=1.3)
    args = ["steer", str(ROBOTS / "ppr.toml"), "--plant", str(plant), "--replan", "--max-cycles", "1"]
    result = CliRunner().invoke(main, [*args, "--tolerance", "1e-8", "--out", str(out)])
    assert result.exit_code == 1, result.output
    assert "1 cycle run" in result.output and "Traceback" not in result.output
    doc = json.loads((out / "steer.json").read_text())
    assert doc["execution"]["replan"]["reached"] is False
    assert (out / "trajectory.csv").exists()
    assert (out / "replan.svg").read_text().count("<svg") == 1 and (out / "replan.pdf").read_bytes()[:4] == b"%PDF"


@pytest.mark.parametrize("args", [["--tolerance", "0"], ["--max-cycles", "0"], ["--tolerance", "inf"]])
def test_bad_replanning_options_are_refused(tmp_path, args):
    out = tmp_path / "out"
    result = CliRunner().invoke(main, ["steer", str(ROBOTS / "ppr.toml"), "--replan", *args, "--out", str(out)])
    assert result.exit_code == 2, result.output
    assert args[0] in result.output and not out.exists()
