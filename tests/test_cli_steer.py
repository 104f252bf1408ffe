"""`eectl steer` from the command line: the issue's four commands, outputs, refusals."""

import json
import math
import re
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from eectl.cli import main

ROBOTS = Path(__file__).resolve().parent.parent / "robots"
ROOT_DATA = Path(__file__).resolve().parent / "data" / "robots"
SPEC_FIELDS = {
    "robot",
    "coordinates",
    "active",
    "passive",
    "form",
    "segments",
    "cycles",
    "phase1_time",
    "total_time",
    "final_state",
    "final_error",
    "max_force",
}


def run(args, tmp_path):
    out = tmp_path / "out"
    result = CliRunner().invoke(main, ["steer", *map(str, args), "--out", str(out)])
    return result, out


@pytest.mark.parametrize(
    "args",
    [
        [ROBOTS / "ppr.toml"],
        [ROBOTS / "ppr.toml", "--start", "0.3,-0.2,0.4", "--goal", "0,0,0"],
        [ROBOTS / "ppr.toml", "--start", "0,0.2,0", "--goal", "0,0,0"],
        [
            ROBOTS / "prr.toml",
            "--start",
            "0,0.3,0.6",
            "--goal",
            "0.2,0.3,0.6",
            "--passive",
            "q1",
            "--cycle-time",
            "8",
            "--max-accel",
            "1,1",
        ],
    ],
    ids=["sect61", "phase1", "rest", "prr"],
)
def test_the_four_commands_of_the_issue(tmp_path, args):
    result, out = run(args, tmp_path)
    assert result.exit_code == 0, result.output
    doc = json.loads((out / "steer.json").read_text())
    assert SPEC_FIELDS <= doc.keys()
    assert doc["final_error"] <= 1e-9
    assert set(doc["final_state"]) == {"q", "qd"}
    assert "timing" not in doc  # seconds stay out of the file (reproducible byte for byte)
    for seg in doc["segments"]:
        assert set(seg) == {"t0", "t1", "u", "phase"} and seg["phase"] in (1, 2) and len(seg["u"]) == 2
    assert doc["segments"][-1]["t1"] == pytest.approx(doc["total_time"])
    for cycle in doc["cycles"]:
        assert len(cycle["U"]) == 2 and cycle["duration"] > 0
    lines = (out / "trajectory.csv").read_text().splitlines()
    assert lines[0].startswith("t,q1,q2,q3,dq1,dq2,dq3,u1,u2,Fx,Fy")
    assert "final error" in result.stdout
    # the CSV ends at the end (issue 13): its last row is the verified final state at total_time
    last = [float(x) for x in lines[-1].split(",")]
    assert last[0] == pytest.approx(doc["total_time"], abs=1e-9)  # the CSV has 12 significant digits
    assert last[1:7] == pytest.approx(doc["final_state"]["q"] + doc["final_state"]["qd"], abs=1e-9)


def test_the_csv_ends_at_total_time_when_dt_does_not_divide_it(tmp_path):
    result, out = run([ROBOTS / "ppr.toml", "--start", "0.3,-0.2,0.4", "--goal", "0,0,0", "--dt", "0.0123"], tmp_path)
    assert result.exit_code == 0, result.output
    doc = json.loads((out / "steer.json").read_text())
    times = [float(line.split(",")[0]) for line in (out / "trajectory.csv").read_text().splitlines()[1:]]
    assert times[-1] == pytest.approx(doc["total_time"], abs=1e-9) and doc["total_time"] % 0.0123 > 1e-6
    assert all(0 < b - a <= 0.0123 + 1e-9 for a, b in zip(times, times[1:]))


@pytest.mark.parametrize(
    "args,word",
    [
        (["--goal", "1,2"], "--goal"),
        (["--goal", "a,b,c"], "--goal"),
        (["--max-accel", "0,1"], "--max-accel"),
        (["--max-accel", "1"], "--max-accel"),
        (["--passive", "q9"], "--passive"),
        (["--cycle-time", "-1"], "--cycle-time"),
        (["--dt", "1e-9"], "--dt"),
        # issue 9: values that were replaced silently, overflowed, or ran for minutes with unbounded memory
        (["--dt", "0"], "--dt"),
        (["--dt", "nan"], "--dt"),
        (["--dt", "inf"], "--dt"),
        (["--dt", "8e-6"], "--dt"),
        (["--cycle-time", "nan"], "--cycle-time"),
        (["--cycle-time", "10000"], "--cycle-time"),
        (["--start", "1e300,0,0"], "--start"),
        (["--goal", "nan,0,0"], "--goal"),
        (["--max-accel", "1e300,1e300"], "--max-accel"),
        (["--phase1-gain", "1e-12,1e-12"], "--phase1-gain"),
        (["--phase1-gain", "1e-5,1e-5", "--start", "0.9,0,0.5", "--dt", "0.001"], "--phase1-gain"),
        (["--cycle-time", "900", "--dt", "0.001"], "--cycle-time"),
    ],
)
def test_bad_values_exit_2_and_write_nothing(tmp_path, args, word):
    result, out = run([ROBOTS / "ppr.toml", *args], tmp_path)
    assert result.exit_code == 2
    assert word in result.output
    assert "Traceback" not in result.output
    lines = result.stderr.strip().splitlines()  # progress lines, then the one error line
    assert lines[-1].startswith("eectl: error: ") and all(x.startswith("eectl: ") for x in lines)
    assert sum(x.startswith("eectl: error: ") for x in lines) == 1
    assert not out.exists()


@pytest.mark.parametrize(
    "args,word",
    [
        (["--goal", "0,3,0", "--max-accel", "0.01,0.01"], "cycles"),
        (["--goal", "0,0,1.5707963267948966", "--passive", "q2"], "singular"),
    ],
)
def test_unreachable_goals_exit_1_with_the_reason_and_write_nothing(tmp_path, args, word):
    result, out = run([ROBOTS / "ppr.toml", *args], tmp_path)
    assert result.exit_code == 1
    assert word in result.output and "Traceback" not in result.output
    assert not out.exists()


def test_same_input_same_files_byte_for_byte_and_the_timing_on_stdout(tmp_path):
    first, out1 = run([ROBOTS / "ppr.toml", "--no-cache", "--json"], tmp_path / "a")
    second, out2 = run([ROBOTS / "ppr.toml", "--json"], tmp_path / "b")  # from the cache
    third, out3 = run([ROBOTS / "ppr.toml", "--no-cache"], tmp_path / "c")
    for name in ("steer.json", "trajectory.csv"):
        assert (out1 / name).read_bytes() == (out2 / name).read_bytes() == (out3 / name).read_bytes()
    fresh, cached = json.loads(first.stdout), json.loads(second.stdout)
    assert fresh["timing"]["plan_s"] > 0 and set(fresh["timing"]) == {"model_s", "plan_s", "verify_s"}
    assert cached["timing"] == {**fresh["timing"], "cached": True}  # the seconds it took when computed
    assert {k: v for k, v in fresh.items() if k != "timing"} == json.loads((out1 / "steer.json").read_text())
    assert "verification" in third.stdout


def test_a_cached_plan_needs_neither_sympy_nor_numpy(tmp_path):
    import subprocess
    import sys

    script = (
        "import sys\n"
        "from eectl.cli import main\n"
        f"sys.argv = ['eectl', 'steer', {str(ROBOTS / 'ppr.toml')!r}, '--out', {str(tmp_path / 'out')!r}]\n"
        "try:\n    main()\nexcept SystemExit as e:\n    assert e.code in (0, None)\n"
        "assert 'sympy' not in sys.modules and 'numpy' not in sys.modules\n"
    )
    first = subprocess.run(
        [sys.executable, "-c", script.replace("assert 'sympy'", "pass  # ")], capture_output=True, text=True
    )
    assert first.returncode == 0, first.stderr
    second = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True)
    assert second.returncode == 0, second.stderr
    assert "plan read from the cache" in second.stderr


def test_a_search_in_the_general_form_stops_with_its_reason(tmp_path, monkeypatch):
    """issue 13: a 3R arm whose partitions are all in general form sat at 'planning' for 22 minutes;
    the least-squares shooting now has a budget shared by the partitions, then exit 1 with why
    (here without the cycle-coast-cycle search, which plans this task: the next test)."""
    import time

    from eectl.steering import budget, coasts

    monkeypatch.setattr(budget, "SHOOTING_BUDGET", 20_000)
    monkeypatch.setattr(coasts, "meet", lambda *args: None)
    robot = Path(__file__).resolve().parent / "data" / "robots" / "rrr_horizontal.toml"
    t0 = time.monotonic()
    result, out = run([robot, "--start", "0.1,0.9,-0.7", "--goal", "0.3,0.5,-0.4"], tmp_path)
    assert result.exit_code == 1
    assert re.search(r"no plan found within the [\d,]+ model evaluations of shooting allowed", result.output)
    assert "with a triangular or Caplygin partition" not in result.output  # it has none to suggest
    assert "--cycle-time" in result.output
    assert not out.exists() or not any(out.iterdir())
    assert time.monotonic() - t0 < 120  # the analysis, then about 1 s of planning (a hang guard)


def test_a_brief_search_out_of_its_evaluations_says_it_was_brief(tmp_path, monkeypatch):
    """The general form's least-squares shooting runs briefly (BRIEF_SEARCH) after the
    cycle, coast and cycle search.  When it, not the whole budget, runs out, the refusal says so,
    not 'within the 5,000 model evaluations of shooting allowed' (as if that were the budget)."""
    from eectl.steering import coasts, constants

    monkeypatch.setattr(coasts, "meet", lambda *args: None)
    given = ["--start", "0.1,0.9,-0.7", "--goal", "0.3,0.5,-0.4", "--passive", "q1"]
    result, out = run([ROOT_DATA / "rrr_horizontal.toml", *given], tmp_path)
    assert result.exit_code == 1
    assert f"nor a brief least-squares shooting ({constants.BRIEF_SEARCH:,} model evaluations)" in result.output
    assert "of shooting allowed" not in result.output and "--cycle-time" in result.output
    assert not out.exists() or not any(out.iterdir())


@pytest.mark.parametrize(
    "passive, start, goal",
    [
        (None, "0.1,0.9,-0.7", "0.3,0.5,-0.4"),  # the issue's all-general 3R, eectl choosing
        ("q1", "0,0.7,-0.5", "0.6,0.7,-0.5"),  # q1 alone moves: no phase 1, a cycle, a coast, a cycle
        ("q3", "0.345639,-0.440215,2.387741", "-2.230168,-1.030784,-1.11985"),  # after a long phase 1
    ],
)
def test_the_all_general_3r_moves_from_rest_to_rest(tmp_path, passive, start, goal):
    """issue 13: every partition of the 3R is in general form (q_b'' depends on q_b'), and from rest
    nearly every cycle changes q_b' one way, so no single cycle goes from rest to rest; it was
    refused.  A first cycle, a coast along the drift and a last cycle found where the coast's orbit
    meets the set the last cycle stops from (`meeting.meet`) reach the goal, verified on (3)."""
    extra = [] if passive is None else ["--passive", passive]
    result, out = run([ROOT_DATA / "rrr_horizontal.toml", "--start", start, "--goal", goal, *extra], tmp_path)
    assert result.exit_code == 0, result.output
    doc = json.loads((out / "steer.json").read_text())
    assert doc["form"] == "general" and doc["final_error"] <= 1e-9
    assert doc["final_state"]["q"] == pytest.approx([float(x) for x in goal.split(",")], abs=1e-9)
    assert doc["final_state"]["qd"] == pytest.approx([0, 0, 0], abs=1e-9)
    assert 1 <= len(doc["cycles"]) <= 2
    last = doc["cycles"][-1]
    assert any(s["u"] == [0.0, 0.0] and s["t1"] <= last["t0"] + 1e-9 for s in doc["segments"] if s["phase"] == 2)


def test_the_general_forms_search_shortens_its_cycles_where_the_given_ones_find_no_plan(tmp_path):
    """issue 13 ("cycles of adaptive ... duration"): after phase 1 the 3R's free link q3 spins at
    1.1 rad/s, and where the last cycles of 8 s must start folds within 0.06 of U2; no crossing
    refines.  Cycles of half the time (`constants.SHORTER`) plan it, verified on (3)."""
    start, goal = "2.251538,1.420356,-2.353902", "0.45284,2.533962,0.500311"
    result, out = run([ROOT_DATA / "rrr_horizontal.toml", "--start", start, "--goal", goal], tmp_path)
    assert result.exit_code == 0, result.output
    doc = json.loads((out / "steer.json").read_text())
    assert doc["final_error"] <= 1e-9 and doc["options"]["cycle_time"] == 8.0
    assert doc["cycles"] and all(c["duration"] in (4.0, 3.5) for c in doc["cycles"])
    assert doc["velocity_change_curve"]["U2_star"] == doc["cycles"][0]["U"][1]


@pytest.mark.parametrize(
    "start, velocity, goal",
    [
        ("1.306235,-0.149988,-0.283532", "0,0,0", "-1.409801,0.690165,-1.780880"),  # laid out again
        ("-3.099241,0.147082,-1.105742", "0,0,0", "1.607201,-1.241328,-0.803363"),  # and q_b = q2 left out
        ("1.306235,-0.149988,-0.283532", "0.094342,0.08601,0.013908", "-1.409801,0.690165,-1.780880"),  # widest
    ],
)
def test_a_change_of_partition_is_laid_out_again_where_the_passive_link_drifts(tmp_path, start, velocity, goal):
    """issue 13: on the all-general 3R every partition's phase 1 crosses its singular set here
    (q2 goes across sin q2 = 0; q_b = q1's det changes sign on the way).  The stretches laid out
    once along the straight way missed, as each stretch's passive link moves off it; laid out
    again from where each one ends (`switching._switching`), leaving out a partition that cannot go on
    from there (in the second task q_b = q2's own plan meets its singular set after the first
    stretch, and q_b = q3 goes on instead), they lead to a plan, verified on (3).  In the third,
    from a moving start, the stretches handed over midway throw q3 by a full turn; handed over
    where both partitions are clearest, they do not.  All three were refused before."""
    given = ["--start", start, "--start-velocity", velocity, "--goal", goal]
    result, out = run([ROOT_DATA / "rrr_horizontal.toml", *given], tmp_path)
    assert result.exit_code == 0, result.output
    doc = json.loads((out / "steer.json").read_text())
    assert doc["final_error"] <= 1e-9
    assert doc["final_state"]["q"] == pytest.approx([float(x) for x in goal.split(",")], abs=1e-9)
    legs = [s["passive"] for s in doc["segments"] if "passive" in s]
    assert len({tuple(p) for p in legs}) >= 2  # the way is shared by partitions
    assert all(c["problem"] for c in doc["partition_choice"]["candidates"])  # no partition alone plans it


@pytest.mark.parametrize(
    "start, goal",
    [("0.5,1.2,-2.6", "-0.3,-0.6,1.2"), ("1,2,-1", "0,-1,0.5")],
)
def test_a_change_of_partition_goes_around_the_stretched_arm(tmp_path, start, goal):
    """issue 13: the straight way of the 3R's (q2, q3) from the start to the goal passes within
    0.011 (0.003) of the stretched arm, (q2, q3) = (0, 0), where J loses rank and every partition's
    det (5) vanishes, so no sequence of partitions covered it (refused, as 2 of the 40 tasks of
    bench_coverage were).  A way around that point (`switching._around`), each side shared by the
    partitions, leads to a plan, verified on (3); and no numpy warning reaches stderr (the
    figure's Fig. 4 curve blew up one of its variants there)."""
    import warnings

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        result, out = run([ROOT_DATA / "rrr_horizontal.toml", "--start", start, "--goal", goal], tmp_path)
    assert result.exit_code == 0, result.output
    assert not [w for w in caught if issubclass(w.category, RuntimeWarning)]
    doc = json.loads((out / "steer.json").read_text())
    assert doc["final_error"] <= 1e-9
    assert doc["final_state"]["q"] == pytest.approx([float(x) for x in goal.split(",")], abs=1e-9)
    assert len({tuple(s["passive"]) for s in doc["segments"] if "passive" in s}) >= 2


def test_a_partition_whose_passive_link_blows_up_takes_only_the_first_stretch(tmp_path):
    """issue 13: on the 3R, q_b = q1's drift grows with q1'^2 and blows up in finite time on the
    way from the start to the goal, though its det (5) stays clear of zero there; q_b = q2's
    first stretch meets its singular set; and q_b = q3 alone does not cover the way (its det
    changes sign a twentieth of the way out).  The stretches of q_b = q1, kept as short as the
    way allows (`switching._brief_legs`), take the elbow across q_b = q3's singular set, and q_b = q3
    plans the rest, verified on (3).  Refused before (bench_coverage, seed 7, rest 18)."""
    start, goal = "-0.9085,0.12,1.6666", "2.5709,-2.1924,2.7233"
    result, out = run([ROOT_DATA / "rrr_horizontal.toml", "--start", start, "--goal", goal], tmp_path)
    assert result.exit_code == 0, result.output
    doc = json.loads((out / "steer.json").read_text())
    assert doc["final_error"] <= 1e-9 and doc["passive"] == ["q3"]
    assert doc["final_state"]["q"] == pytest.approx([float(x) for x in goal.split(",")], abs=1e-9)
    partitions = [s["passive"] for s in doc["segments"]]
    handover = partitions.index(["q3"])  # q_b = q1's stretches first, then q_b = q3's to the end
    assert handover > 0 and set(map(tuple, partitions[:handover])) == {("q1",)} and ["q1"] not in partitions[handover:]
    q1_problem = next(c["problem"] for c in doc["partition_choice"]["candidates"] if c["passive"] == ["q1"])
    assert "q_b' grows without bound" in q1_problem


@pytest.mark.parametrize(
    "start, goal",
    [("-1.7978,2.2534,-2.3452", "-1.277,-0.0449,2.1957"), ("-3.1085,2.0183,1.8665", "-0.2015,-1.2376,-1.3922")],
)
def test_a_passive_link_thrown_by_turns_is_unwound_by_the_last_partitions_cycles(tmp_path, start, goal):
    """issue 13 (bench_coverage, seed 3 rest 13 and seed 7 rest 1): the 3R's first stretch, with q_b =
    q3, throws q3 by a turn (from -2.35 to -8.48 in the first task).  Laid out to the goal's value,
    the way back crossed every singular set on it, and the later stretches made no progress:
    refused.  Laid out to the goal's equivalent nearest q3 (`switching._unwound`), with q_b = q3's
    partition last, its cycles and coasts take q3 the whole turns on to the goal's own value,
    verified on (3)."""
    result, out = run([ROOT_DATA / "rrr_horizontal.toml", "--start", start, "--goal", goal], tmp_path)
    assert result.exit_code == 0, result.output
    doc = json.loads((out / "steer.json").read_text())
    target = [float(x) for x in goal.split(",")]
    assert doc["final_error"] <= 1e-9 and doc["passive"] == ["q3"]
    assert doc["final_state"]["q"] == pytest.approx(target, abs=1e-9)
    q3 = np.loadtxt(out / "trajectory.csv", delimiter=",", skiprows=1)[:, 3]
    assert np.abs(q3 - target[2]).max() > np.pi  # a turn or more away on the way


def test_a_prr_goal_whose_cycles_change_q1_one_way_is_reached_through_another_configuration(tmp_path):
    """issue 13: at the goal's (q2, q3) = (0.15, 2.34) every cycle changes q1' one way; phase 1 from
    the start leaves q1 moving away from its goal, and the task was refused ("no plan reaches
    ... in up to 12 cycles").  The cycles run at another (q2, q3), then q_a moves to the goal:
    verified on the full model, the CSV ending at the goal."""
    result, out = run(
        [ROBOTS / "prr.toml", "--start", "0,2.9,1", "--goal", "0.3,0.15,2.34", "--passive", "q1"], tmp_path
    )
    assert result.exit_code == 0, result.output
    doc = json.loads((out / "steer.json").read_text())
    assert doc["final_error"] <= 1e-9
    assert doc["final_state"]["q"] == pytest.approx([0.3, 0.15, 2.34], abs=1e-9)
    assert doc["after_phase1"]["q"][1:] != pytest.approx([0.15, 2.34], abs=0.1)  # a grid point 0.79 apart
    last = np.loadtxt(out / "trajectory.csv", delimiter=",", skiprows=1)[-1]
    assert last[0] == pytest.approx(doc["total_time"], abs=1e-9) and last[1:4] == pytest.approx(
        [0.3, 0.15, 2.34], abs=1e-9
    )


def test_a_prr_task_no_triangular_plan_reaches_changes_partition_among_all_three(tmp_path):
    """issue 13 (bench_coverage, seed 7, PRR moving 7, eectl choosing): the goal lies 0.009 from
    the singular set of q_b = q1's feedback, on the far side of it from the start, and the crossing
    with another partition finds nothing within its budget; q_b = q2's and q3's (general) phase 1
    cross their own singular sets.  Changing partition on the way among all three, the last one
    general, plans it (it was refused), verified on (3)."""
    robot = tmp_path / "prr.toml"  # without [steer].passive: eectl chooses
    lines = (ROBOTS / "prr.toml").read_text().splitlines(keepends=True)
    robot.write_text("".join(x for x in lines if not x.startswith("passive =")))
    given = ["--start", "-0.6984,-0.375,-1.6364", "--start-velocity", "-0.057,0.0344,-0.0399"]
    result, out = run([robot, *given, "--goal", "-0.195,-2.534,2.9395"], tmp_path)
    assert result.exit_code == 0, result.output
    doc = json.loads((out / "steer.json").read_text())
    assert doc["final_error"] <= 1e-9 and doc["form"] == "general"
    assert doc["final_state"]["q"] == pytest.approx([-0.195, -2.534, 2.9395], abs=1e-9)
    legs = {tuple(s["passive"]) for s in doc["segments"] if "passive" in s}
    assert ("q1",) in legs and len(legs) >= 2
    assert all(c["problem"] for c in doc["partition_choice"]["candidates"])  # no partition alone plans it


def test_a_crossings_approach_goes_slower_where_full_gain_throws_q_b_far(tmp_path):
    """issue 13 (terminal error <= 1e-9): the PPR (explicit) with q_b = q2 from q3 = -0.20 to 1.58
    crosses cos q3 = 0.  Its approach to the singular set at full gain threw q2' to 37 m/s (G~ ~
    sec q3); the helper then braked q2 for 89 s, and the 134 s maneuver ended 5.6e-9 off the goal
    on the full model.  The approach at the gains that throw q2' least ends within 1e-9 (55 s)."""
    given = [
        "--start=-2.9025,2.3639,-0.2028",
        "--start-velocity=-0.095,-0.0256,-0.0939",
        "--goal=0.2993,-1.1174,1.5791",
    ]
    result, out = run([ROBOTS / "ppr_explicit.toml", *given, "--passive", "q2"], tmp_path)
    assert result.exit_code == 0, result.output
    doc = json.loads((out / "steer.json").read_text())
    assert doc["final_error"] <= 1e-9 and doc["total_time"] < 60
    assert any(s.get("passive") == ["q1"] for s in doc["segments"])  # the crossing's helper


def test_a_long_move_coasts_instead_of_running_out_of_cycles(tmp_path):
    """issue 13: with q2 passive (Caplygin, f~ = 0) the PPR coasts in q2 at constant velocity when
    u = 0, so a 6 m move is two velocity-changing cycles and a coast of the right length; before,
    it was refused after 12 cycles."""
    result, out = run([ROBOTS / "ppr.toml", "--start", "0,-3,0.3", "--goal", "0,3,0.3", "--passive", "q2"], tmp_path)
    assert result.exit_code == 0, result.output
    doc = json.loads((out / "steer.json").read_text())
    assert len(doc["cycles"]) == 2 and doc["final_error"] <= 1e-9
    first, last = doc["cycles"]
    end_of_first = first["t0"] + first["duration"]
    (coast,) = [s for s in doc["segments"] if s["t0"] >= end_of_first - 1e-9 and s["t1"] <= last["t0"] + 1e-9]
    assert coast["u"] == [0.0, 0.0] and coast["t1"] - coast["t0"] > 0  # q_b coasts between the two cycles
    assert first["velocity_change"] == pytest.approx(-last["velocity_change"], rel=1e-9)
    assert doc["final_state"]["q"] == pytest.approx([0, 3, 0.3], abs=1e-9)


def test_a_prr_task_across_its_triangular_singular_set_is_planned_through_another_partition(tmp_path):
    """issue 13: the PRR chosen freely, q3 from 0.8 to -0.8, crosses 4 sin q3 + sin(2 q2 + q3) = 0,
    the singular set of q_b = q1.  It ran into a 600 s limit, then was refused (q_b = q2 drifts
    into its own singular set); a stretch of another partition now takes (q2, q3) across, and
    q_b = q1's plan goes on from there, verified on the full model."""
    import json

    text = (ROBOTS / "prr.toml").read_text()
    free = tmp_path / "prr_free.toml"
    free.write_text("\n".join(x for x in text.splitlines() if not x.startswith("passive")))
    result, out = run([free, "--start", "0.2,0.3,0.8", "--goal", "0.5,-0.2,-0.8"], tmp_path)
    assert result.exit_code == 0, result.output
    doc = json.loads((out / "steer.json").read_text())
    assert doc["passive"] == ["q1"] and doc["final_error"] <= 1e-9
    assert {tuple(s["passive"]) for s in doc["segments"]} - {("q1",)}


def test_the_integration_of_9_stops_at_the_singular_set():
    """The reduced model (9) of the PRR, q_b = q2, run from the start above toward the goal: an
    IntegrationError naming the singular set, not a creep along the pole."""
    from eectl.analysis.linearization import linearize
    from eectl.model.dynamics import derive
    from eectl.model.robot import load_robot
    from eectl.steering.cycle import IntegrationError, State, propagate
    from eectl.steering.model import NumericModel
    from eectl.steering.phase1 import phase1_pieces

    robot = load_robot(ROBOTS / "prr.toml")
    model = NumericModel.build(linearize(derive(robot), (1,)), "general", robot.ranges)
    start = State(np.array([0.2, 0.3, 0.8]), np.zeros(3))
    pieces = phase1_pieces(start.q[[0, 2]], start.dq[[0, 2]], np.array([0.5, -0.8]), np.array([1.0, 1.0]))
    with pytest.raises(IntegrationError, match="meets the singular set of \\(5\\)"):
        propagate(model, start, pieces)


def _sloped_q1dd(q3, g=9.81):
    """q1'' at rest with u = 0 (q2'' = q3'' = 0) of the sloped PPR of tests/data, derived by hand: unit
    masses, the rod of length 2 (inertia 1/3 about its centre), sliders along (cos 0.2, sin 0.2) and
    y; B q'' + e = J^T F with q'' = (a, 0, 0) solved for (a, F)."""
    c, s = math.cos(0.2), math.sin(0.2)
    B1 = [3.0, 2 * s, -math.sin(q3 - 0.2)]  # the first column of B
    e = [3 * g * s, 2 * g, g * math.cos(q3)]
    J = [[c, 0.0, -2 * math.sin(q3)], [s, 1.0, 2 * math.cos(q3)]]
    a, _, _ = np.linalg.solve([[B1[i], -J[0][i], -J[1][i]] for i in range(3)], [-x for x in e])
    return a


@pytest.mark.parametrize("passive", [["--passive", "q1"], []], ids=["given", "chosen"])
def test_a_goal_that_is_not_an_equilibrium_exits_2_with_its_residual(tmp_path, passive):
    """issue 32 (a): the sloped vertical PPR, the goal's rod off its equilibria (q3 = 1.2): with u = 0
    at rest q1 accelerates, so no plan can end there; refused before any planning with f~(q, 0),
    whether the partition is given or chosen (it ran into the time limit), nothing written."""
    robot = tmp_path / "sloped.toml"
    lines = (ROOT_DATA / "ppr_sloped_vertical.toml").read_text().splitlines()
    robot.write_text("\n".join(x for x in lines if not x.startswith("passive")))
    result, out = run([robot, "--goal", "-0.2,0.4,1.2", *passive], tmp_path)
    assert result.exit_code == 2, result.output
    line = result.stderr.strip().splitlines()[-1]
    assert line.startswith("eectl: error: --goal: the goal q = [-0.2, 0.4, 1.2] is not an equilibrium of (9)")
    residual = float(re.search(r"\|f~\(q, 0\)\| = ([0-9.e+-]+)", line).group(1))
    # q_b = q1's (the nearest of the three when eectl chooses), printed to 3 digits
    assert residual == pytest.approx(abs(_sloped_q1dd(1.2)), rel=4e-3)
    assert "Traceback" not in result.output and not out.exists()
    if not passive:
        assert "any of its 3 partitions" in line


def test_a_goal_within_the_equilibrium_tolerance_is_planned_and_one_past_it_refused(tmp_path):
    """The tolerance is 1e-9 of the largest |f~(q, 0)| over the joint ranges: the equilibrium's q3
    to the last digit (a residual of ~1e-15) is planned; 1e-7 off it (about 5e-6 m/s^2) is refused,
    the message stating the tolerance; and a file's own goal is refused naming its key."""
    q3 = math.atan2(3 * math.cos(0.2), 2 * math.sin(0.2))
    assert abs(_sloped_q1dd(q3)) < 1e-13
    result, out = run([ROOT_DATA / "ppr_sloped_vertical.toml", "--goal", f"-0.2,0.4,{q3!r}"], tmp_path)
    assert result.exit_code == 0, result.output
    result, out = run([ROOT_DATA / "ppr_sloped_vertical.toml", "--goal", f"-0.2,0.4,{q3 + 1e-7!r}"], tmp_path / "b")
    assert result.exit_code == 2 and "more than the tolerance" in result.stderr and not out.exists()
    text = (ROOT_DATA / "ppr_sloped_vertical.toml").read_text()
    (tmp_path / "own.toml").write_text(text.replace(f"goal = [-0.2, 0.4, {q3!r}]", "goal = [0, 0, 0]"))
    result, out = run([tmp_path / "own.toml"], tmp_path / "c")
    assert result.exit_code == 2
    assert f"{tmp_path / 'own.toml'}: steer.goal: the goal q = [0.0, 0.0, 0.0]" in result.stderr
