"""Tests of eectl.model.robot: the shipped robot files, defaults and extensions.

The bad-input corpus is in test_bad_input.py.
"""

import hashlib
import math
from pathlib import Path

import pytest
import sympy

from eectl.errors import RobotFileError
from eectl.model.robot import Robot, coordinate_symbol, load_robot

ROBOTS = Path(__file__).parents[1] / "robots"


def symbol(name):
    return sympy.Symbol(name, real=True)


@pytest.mark.parametrize("path", sorted(ROBOTS.glob("*.toml")), ids=lambda p: p.name)
def test_every_shipped_robot_loads(path):
    robot = load_robot(path)
    assert isinstance(robot, Robot)
    assert robot.n > robot.m
    assert robot.path == str(path)
    assert robot.content_hash == hashlib.sha256(path.read_bytes()).hexdigest()
    assert (robot.joints is None) != (robot.explicit is None)


def test_ppr_chain():
    """The PPR robot of Sect. 3.2 / 6.1: unit masses, a rod of length l = 2."""
    robot = load_robot(ROBOTS / "ppr.toml")
    l = symbol("l")
    assert (robot.name, robot.n, robot.m) == ("PPR", 3, 2)
    assert robot.coordinates == ("q1", "q2", "q3")
    assert [j.type for j in robot.joints] == ["prismatic", "prismatic", "revolute"]
    assert robot.joints[0].axis == 0
    assert robot.joints[1].axis == sympy.pi / 2
    link3 = robot.joints[2].link
    assert link3.inertia == l**2 / 12
    assert (link3.length, link3.com, link3.mass) == (l, l / 2, 1)
    assert robot.joints[0].link == robot.joints[1].link
    assert robot.joints[0].link.length == 0
    assert robot.parameters == (("l", 2),)
    assert isinstance(robot.parameters[0][1], sympy.Integer)
    assert link3.inertia.xreplace(robot.parameter_values) == sympy.Rational(1, 3)
    assert robot.base == (sympy.Rational(3, 2), 2)
    assert robot.plane == "horizontal"
    assert robot.gravity == sympy.Rational(981, 100)
    assert robot.ranges == ((-1.0, 1.0), (-1.0, 1.0), (-math.pi, math.pi))
    assert robot.title.startswith("Planar PPR robot")
    assert robot.source.startswith("De Luca")
    steer = robot.steer
    assert steer.start == (0.0, 0.5, 0.0)
    assert steer.start_velocity == (0.0, 0.05, 0.0)
    assert steer.goal == (0.0, 0.0, 0.0)
    assert steer.passive == ("q2",)
    assert steer.cycle_time == 8.0 and isinstance(steer.cycle_time, float)
    assert steer.max_accel == (1.0, 1.0)
    assert steer.phase1_gain is None


def test_prr_chain():
    """The PRR robot of Sect. 3.1 / 4.1: d2 = l2/2, d3 = l3/2."""
    robot = load_robot(ROBOTS / "prr.toml")
    parameters = dict(robot.parameters)
    assert (robot.name, robot.n, robot.m) == ("PRR", 3, 2)
    assert [j.type for j in robot.joints] == ["prismatic", "revolute", "revolute"]
    assert list(parameters) == ["m1", "m2", "m3", "l2", "l3", "d2", "d3", "I2", "I3"]
    assert parameters["d2"] == sympy.Rational(1, 2)
    assert parameters["d3"] == sympy.Rational(1, 2)
    assert all(v.is_Rational for v in parameters.values())
    link2 = robot.joints[1].link
    assert (link2.mass, link2.length, link2.com, link2.inertia) == tuple(symbol(k) for k in ("m2", "l2", "d2", "I2"))
    assert robot.base == (0, 0)
    assert robot.steer.passive == ("q1",)
    assert robot.steer.start_velocity is None


def test_ppr_explicit():
    """The PPR robot entered as B(q3), p(q) of Sect. 3.2."""
    robot = load_robot(ROBOTS / "ppr_explicit.toml")
    a1, a2, a3, a4, l = (symbol(k) for k in ("a1", "a2", "a3", "a4", "l"))
    q1, q2, q3 = (coordinate_symbol(k) for k in ("q1", "q2", "q3"))
    assert (robot.name, robot.n, robot.m) == ("PPR_explicit", 3, 2)
    assert robot.joints is None
    model = robot.explicit
    expected = sympy.Matrix(
        [[a1, 0, -a4 * sympy.sin(q3)], [0, a2, a4 * sympy.cos(q3)], [-a4 * sympy.sin(q3), a4 * sympy.cos(q3), a3]]
    )
    assert model.inertia == expected
    assert isinstance(model.inertia, sympy.ImmutableMatrix)
    assert model.potential == 0
    assert model.task == (sympy.Rational(3, 2) + q1 + l * sympy.cos(q3), 2 + q2 + l * sympy.sin(q3))
    assert model.ranges == ((-math.pi, math.pi),) * 3
    assert dict(robot.parameters)["a3"] == sympy.Rational(4, 3)


CHAIN = """
name = "two_links"

[[joints]]
name = "x"
type = "prismatic"
link = { mass = 1 }

[[joints]]
name = "y"
type = "prismatic"
axis = "pi/2"
link = { mass = 1 }

[[joints]]
name = "th"
type = "revolute"
link = { mass = 1, length = 1 }
"""


def write(tmp_path, text, name="robot.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_defaults(tmp_path):
    robot = load_robot(write(tmp_path, CHAIN))
    assert robot.title == "two_links"
    assert robot.source == ""
    assert robot.parameters == ()
    assert robot.joints[1].axis == sympy.pi / 2
    assert robot.steer.goal is None and robot.steer.passive is None


def test_expressions_in_ranges_gravity_and_steer(tmp_path):
    text = """
name = "vertical"
plane = "vertical"
gravity = "g0"

[parameters]
g0 = 9.81
h = "g0/2"

[[joints]]
name = "x"
type = "prismatic"
link = { mass = 1 }

[[joints]]
name = "th"
type = "revolute"
range = ["-pi/2", "pi/2"]
link = { mass = 1, length = 1 }

[[joints]]
name = "ph"
type = "revolute"
link = { mass = 1, length = 1 }

[steer]
goal = ["h", 0, "pi"]
phase1_gain = [0.5, 2]
"""
    robot = load_robot(write(tmp_path, text))
    assert robot.gravity == symbol("g0")
    assert dict(robot.parameters) == {"g0": sympy.Rational(981, 100), "h": sympy.Rational(981, 200)}
    assert robot.ranges[1] == (-math.pi / 2, math.pi / 2)
    assert robot.steer.goal == (4.905, 0.0, math.pi)
    assert robot.steer.phase1_gain == (0.5, 2.0)


def test_explicit_ranges_extension(tmp_path):
    text = """
name = "pendulum_on_cart"
[explicit]
coordinates = ["s", "th"]
inertia = [[2, "cos(th)"], ["cos(th)", 1]]
potential = "9.81*cos(th)"
task = ["s + sin(th)"]
ranges = [[-2, 2], ["-pi/4", "pi/4"]]
"""
    robot = load_robot(write(tmp_path, text))
    assert robot.explicit.ranges == ((-2.0, 2.0), (-math.pi / 4, math.pi / 4))
    assert robot.m == 1
    th = coordinate_symbol("th")
    assert robot.explicit.potential == sympy.Rational(981, 100) * sympy.cos(th)


def test_symmetry_up_to_simplification(tmp_path):
    text = """
name = "sym"
[explicit]
coordinates = ["a", "b", "c"]
inertia = [["2", "sin(b)**2", "0"], ["1 - cos(b)**2", "2", "0"], ["0", "0", "1"]]
task = ["a", "b"]
"""
    inertia = load_robot(write(tmp_path, text)).explicit.inertia
    assert inertia == inertia.T


def test_unreadable_file(tmp_path):
    with pytest.raises(RobotFileError, match="cannot read"):
        load_robot(tmp_path / "missing.toml")
    with pytest.raises(RobotFileError, match="cannot read"):
        load_robot(tmp_path)


def test_error_names_file_key_and_problem(tmp_path):
    path = write(tmp_path, CHAIN.replace("link = { mass = 1, length = 1 }", "link = { mass = -2 }"))
    with pytest.raises(RobotFileError) as info:
        load_robot(path)
    assert info.value.key == "joints[3].link.mass"
    assert str(info.value) == f"{path}: joints[3].link.mass: negative mass (-2)"
