"""URDF in and out (eectl/model/urdf.py, issue 11, part 4).

- Round trip: robot file -> ``write_urdf`` -> ``load_robot`` gives the same B(q), c(q, q') + e(q),
  p(q) and J(q) at random states, for every chain in robots/ and several in tests/data/robots/.
- Pinocchio (an independent reader of URDF): its CRBA and RNEA on the exported URDF give eectl's B
  and c + e, its frame kinematics p and J; and on a hand-written URDF that uses what the reader maps
  (a fixed joint before the chain, joint origins off the link's x axis, a yawed prismatic joint,
  fixed links with mass merged into the moving ones, a tilted inertial frame, the ``<eectl>`` element),
  pinocchio and eectl agree on the same file.
- Refusals: through the CLI, exit 2, one line naming the file and the element, nothing written.
- ``eectl analyze x.urdf`` gives the analysis of the robot file it was exported from.
"""

from __future__ import annotations

import json
import math
import os
import re
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from eectl.cli import main
from eectl.errors import ModelNote, RobotFileError
from eectl.limits import MAX_JOINTS
from eectl.model.dynamics import derive
from eectl.model.numeric import lambdify
from eectl.model.robot import load_robot
from eectl.model.urdf import MAX_DEPTH
from eectl.model.urdf_export import TIP, write_urdf

ROOT = Path(__file__).resolve().parent.parent
DATA = ROOT / "tests" / "data" / "robots"
CHAINS = [ROOT / "robots" / name for name in ("ppr.toml", "ppr_sect61_variant.toml", "prr.toml")] + [
    DATA / name
    for name in (
        "ppp_horizontal.toml",
        "ppr_vertical_slider.toml",
        "pprr.toml",
        "prr_quarter_inertia.toml",
        "rrr_horizontal.toml",
        "rrr_vertical.toml",
    )
]
#: A chain with what the shipped robots lack: a revolute offset, a prismatic joint at 60 degrees to a
#: turned link, a base offset, parameters, a negative centre of mass, gravity other than 9.81.
OFFSETS = """\
name = "offsets"
plane = "vertical"
gravity = 3.7
base = [0.25, -0.5]
[parameters]
l = 0.8
[[joints]]
name = "a"
type = "revolute"
axis = 0.4
range = [-2, 2.5]
link = { mass = 1.3, length = "l", com = "l/3", inertia = 0.07 }
[[joints]]
name = "s"
type = "prismatic"
axis = "pi/3"
range = [-0.5, 0.75]
link = { mass = 0.6, length = 0.3, com = -0.1, inertia = 0.02 }
[[joints]]
name = "b"
type = "revolute"
axis = -1.1
link = { mass = 0.9, length = 0.7, com = 0.35, inertia = "0.9*0.7**2/12" }
"""
#: The field's robots (issue 32): joint inputs (acrobot, pendubot, passive joints) and a tip wrench (rprr).
FIELD = sorted((ROOT / "tests" / "data" / "field").glob("*.toml"))
TOL = 1e-12  # relative to the largest entry: the round trip changes numbers in their last digit only


def offsets_robot(tmp_path) -> Path:
    path = tmp_path / "offsets.toml"
    path.write_text(OFFSETS)
    return path


def functions(robot):
    """B, c + e, p and J of a robot as numpy functions of (q, q')."""
    dyn = derive(robot)
    return [lambdify([M], dyn.q + dyn.dq) for M in (dyn.B, dyn.c + dyn.e, dyn.p, dyn.J)]


def close(a, b, tol=TOL):
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return np.allclose(a, b, rtol=0, atol=tol * max(1.0, np.abs(b).max()))


def exported(path, tmp_path) -> Path:
    target = tmp_path / (Path(path).stem + ".urdf")
    target.write_text(write_urdf(load_robot(path)))
    return target


@pytest.mark.parametrize("path", [*CHAINS, *FIELD, "offsets"], ids=lambda p: Path(p).stem)
def test_round_trip_keeps_the_model(path, tmp_path):
    path = offsets_robot(tmp_path) if path == "offsets" else path
    robot = load_robot(path)
    back = load_robot(exported(path, tmp_path))
    assert (back.name, back.title, back.source, back.plane, back.coordinates) == (
        robot.name,
        robot.title,
        robot.source,
        robot.plane,
        robot.coordinates,
    )
    assert float(back.gravity) == float(robot.gravity)
    assert [float(x) for x in back.base] == [float(x) for x in robot.base]
    assert [j.type for j in back.joints] == [j.type for j in robot.joints]
    assert back.ranges == robot.ranges
    assert back.actuation == robot.actuation and back.inputs == robot.inputs
    rng = np.random.default_rng(11)
    for before, after in zip(functions(robot), functions(back)):
        for _ in range(8):
            args = (*rng.uniform(-2, 2, robot.n), *rng.uniform(-1.5, 1.5, robot.n))
            assert close(after(*args)[0], before(*args)[0])


# --- pinocchio ------------------------------------------------------------------------------------


def pinocchio_agrees(text, robot, tip, rng, plane=np.eye(3), states=10):
    """Pinocchio's model of the URDF ``text`` against eectl's model of ``robot``, at random states.

    ``plane``: the world directions of the robot's x, y and of the normal of its plane (rows). Gravity is
    along the plane's -y in a vertical plane: URDF's -z for a URDF in the x-z plane, the world's -y where an
    ``<eectl>`` element says a z = 0 plane is vertical.  B is CRBA; c is RNEA at zero acceleration minus
    the generalized gravity e; the input map J against the rows of the identity (joint inputs) or the tip
    frame's Jacobian in LOCAL_WORLD_ALIGNED: (x, y) of the plane and, for a tip wrench, the turn about its
    normal.  The tip stays at one offset along the normal.
    """
    pin = pytest.importorskip("pinocchio", reason="pinocchio is a test extra: pip install -e '.[test]'")
    model = pin.buildModelFromXML(text)
    assert list(model.names)[1:] == list(robot.coordinates)  # pinocchio orders a chain base to tip
    assert model.nv == robot.n
    if robot.plane == "vertical":  # URDF's -z for the x-z plane (9.81 unless the <eectl> element says otherwise)
        model.gravity.linear = -float(robot.gravity) * plane[1]
    data, frame = model.createData(), model.getFrameId(tip, pin.FrameType.BODY)
    dyn = derive(robot)
    B, c, e, J = (lambdify([M], dyn.q + dyn.dq) for M in (dyn.B, dyn.c, dyn.e, dyn.J))
    offsets = []  # of the tip along the normal
    for _ in range(states):
        q, v = rng.uniform(-2, 2, robot.n), rng.uniform(-1.5, 1.5, robot.n)
        args, qp = (*q, *v), pinocchio_q(model, q)
        M = pin.crba(model, data, qp)
        M = np.triu(M) + np.triu(M, 1).T  # CRBA fills the upper triangle
        gravity = pin.computeGeneralizedGravity(model, data, qp)
        assert close(B(*args)[0], M, 1e-9)
        assert close(e(*args)[0][:, 0], gravity, 1e-9)
        assert close(c(*args)[0][:, 0], pin.rnea(model, data, qp, v, np.zeros(robot.n)) - gravity, 1e-9)
        pin.framesForwardKinematics(model, data, qp)
        offsets.append(plane[2] @ data.oMf[frame].translation)
        Jp = pin.computeFrameJacobian(model, data, qp, frame, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        if robot.actuation.kind == "joints":
            expected = np.eye(robot.n)[[model.getJointId(name) - 1 for name in robot.actuation.joints]]
        else:
            rows = [plane[0] @ Jp[:3], plane[1] @ Jp[:3]] + [plane[2] @ Jp[3:]] * (robot.actuation.kind == "tip-wrench")
            expected = np.array(rows)
        assert close(J(*args)[0], expected, 1e-12)
    assert np.ptp(offsets) < 1e-12


def pinocchio_q(model, q):
    """pinocchio's configuration of joint angles ``q``: (cos, sin) for a continuous joint (nq = 2)."""
    parts = [[math.cos(x), math.sin(x)] if model.joints[i + 1].nq == 2 else [x] for i, x in enumerate(q)]
    return np.array([x for part in parts for x in part])


@pytest.mark.parametrize(
    "path",
    [
        ROOT / "robots" / "ppr.toml",
        ROOT / "robots" / "prr.toml",
        DATA / "rrr_vertical.toml",
        DATA / "ppr_vertical_slider.toml",
        "offsets",
    ],
    ids=lambda p: Path(p).stem,
)
def test_pinocchio_reads_the_exported_urdf_as_eectl_models_the_robot_file(path, tmp_path):
    path = offsets_robot(tmp_path) if path == "offsets" else path
    robot = load_robot(path)
    pinocchio_agrees(write_urdf(robot), robot, TIP, np.random.default_rng(5), _plane_of(robot))


@pytest.mark.parametrize("path", FIELD, ids=lambda p: p.stem)
def test_pinocchio_reads_the_field_robots_exported_with_their_inputs(path):
    """The inputs written back (a transmission per actuated joint, or <eectl inputs="tip-wrench">):
    pinocchio's B, c, e and J'u (the identity's rows, or the tip's Jacobian) are eectl's."""
    robot = load_robot(path)
    assert robot.actuation.kind in ("joints", "tip-wrench")  # what this test is for
    pinocchio_agrees(write_urdf(robot), robot, TIP, np.random.default_rng(13), _plane_of(robot))


def test_pinocchio_gives_drake_acrobots_crba_and_gravity(tmp_path):
    """Drake's acrobot as pinocchio reads it (once its implicit world link is declared): CRBA, RNEA and
    the generalized gravity are eectl's B, c and e at random joint values, and J = [0, 1] (the elbow)."""
    text = DRAKE_ACROBOT.read_text().replace('<link name="base_link">', '<link name="world"/><link name="base_link">')
    with pytest.warns(ModelNote):
        robot = load_robot(DRAKE_ACROBOT)
    plane = np.array([[-1, 0, 0], [0, 0, 1], [0, 1, 0]])  # (e1, e2, d): the module docstring's choice for axes +y
    pinocchio_agrees(text, robot, "lower_link", np.random.default_rng(17), plane)
    dyn = derive(robot)
    assert lambdify([dyn.J], dyn.q)(0.3, -1.2)[0].tolist() == [[0.0, 1.0]]


def _at(x, y, angle):
    """The point (x, y) turned by ``angle``, as URDF text."""
    return f"{math.cos(angle) * x - math.sin(angle) * y!r} {math.sin(angle) * x + math.cos(angle) * y!r}"


def general_urdf():
    """A URDF that uses every mapping of the reader (see the module docstring); vertical plane, g = 9.81."""
    d1 = math.atan2(0.3, 0.8)  # link 1's next joint and centre of mass lie along this direction
    d2 = d1 - 0.75  # link 2 (prismatic; flange yaw 0.25, origin yaw 0.5) keeps link 1's robot-file frame
    inertial = (
        '<inertial><origin xyz="{} 0" rpy="{}"/><mass value="{}"/>'
        '<inertia ixx="{}" ixy="0.01" ixz="0.02" iyy="{}" iyz="-0.01" izz="{}"/></inertial>'
    )
    return f"""<?xml version="1.0"?>
<robot name="general">
  <eectl plane="vertical"/>
  <link name="world"/>
  <link name="base_link">{inertial.format("0.1 0.1", "0 0 0", 5.0, 0.1, 0.1, 0.1)}</link>
  <joint name="mount" type="fixed">
    <parent link="world"/><child link="base_link"/><origin xyz="0.2 -0.1 0" rpy="0 0 0.3"/>
  </joint>
  <joint name="j1" type="revolute">
    <parent link="base_link"/><child link="l1"/><origin xyz="0.1 0.05 0" rpy="0 0 0.2"/>
    <axis xyz="0 0 1"/><limit lower="-2" upper="2" effort="1" velocity="1"/>
  </joint>
  <link name="l1">{inertial.format("0.4 0.15", "0 0 0", 1.2, 0.05, 0.05, 0.06)}</link>
  <joint name="flange_mount" type="fixed">
    <parent link="l1"/><child link="flange"/><origin xyz="0.6 0.225 0" rpy="0 0 0.25"/>
  </joint>
  <link name="flange">{inertial.format("0 0", "0.4 -0.2 0.7", 0.3, 0.01, 0.02, 0.015)}</link>
  <joint name="j2" type="prismatic">
    <parent link="flange"/><child link="l2"/><origin xyz="{_at(0.2, 0.075, -0.25)} 0" rpy="0 0 0.5"/>
    <axis xyz="0.6 0.8 0"/><limit lower="-0.5" upper="0.5" effort="1" velocity="1"/>
  </joint>
  <link name="l2">{inertial.format(_at(0.2, 0, d2), "0 0 0", 0.8, 0.02, 0.02, 0.03)}</link>
  <joint name="j3" type="revolute">
    <parent link="l2"/><child link="l3"/><origin xyz="{_at(0.5, 0, d2)} 0" rpy="0 0 -0.2"/>
    <axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="1" velocity="1"/>
  </joint>
  <link name="l3">{inertial.format("0.3 0", "0.1 0.2 0.3", 0.7, 0.03, 0.04, 0.05)}</link>
  <joint name="tool_mount" type="fixed">
    <parent link="l3"/><child link="tool"/><origin xyz="0.6 0 0" rpy="0 0 0"/>
  </joint>
  <link name="tool">{inertial.format("0.05 0", "0 0 0", 0.2, 0.001, 0.001, 0.002)}</link>
</robot>
"""


def test_pinocchio_and_eectl_read_a_general_urdf_alike(tmp_path):
    text = general_urdf()
    (tmp_path / "general.urdf").write_text(text)
    robot = load_robot(tmp_path / "general.urdf")
    assert robot.coordinates == ("j1", "j2", "j3") and robot.plane == "vertical"
    assert [j.type for j in robot.joints] == ["revolute", "prismatic", "revolute"]
    assert robot.ranges == ((-2.0, 2.0), (-0.5, 0.5), (-3.0, 3.0))
    pinocchio_agrees(text, robot, "tool", np.random.default_rng(7))


def _plane_of(robot):
    """The world directions (rows x, y, normal) of the plane that write_urdf puts a robot in."""
    return np.array([[1, 0, 0], [0, 0, 1], [0, -1, 0]]) if robot.plane == "vertical" else np.eye(3)


# --- refusals -------------------------------------------------------------------------------------

ARM = """<?xml version="1.0"?>
<robot name="arm">
  <link name="base"/>
  <joint name="j1" type="prismatic">
    <parent link="base"/><child link="l1"/><origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="1 0 0"/>
  </joint>
  <link name="l1"><inertial><mass value="1"/>
    <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial></link>
  <joint name="j2" type="revolute">
    <parent link="l1"/><child link="l2"/><origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
  </joint>
  <link name="l2"><inertial><origin xyz="0.5 0 0"/><mass value="1"/>
    <inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial></link>
  <joint name="j3" type="revolute">
    <parent link="l2"/><child link="l3"/><origin xyz="1 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
  </joint>
  <link name="l3"><inertial><origin xyz="0.5 0 0"/><mass value="1"/>
    <inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial></link>
  <joint name="tool" type="fixed"><parent link="l3"/><child link="tool"/><origin xyz="1 0 0"/></joint>
  <link name="tool"/>
</robot>
"""
BRANCH = (
    '<joint name="j4" type="revolute"><parent link="l2"/><child link="l4"/><axis xyz="0 0 1"/></joint>'
    '<link name="l4"><inertial><mass value="1"/>'
    '<inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial></link>\n</robot>'
)
J2 = '<origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>'
J1 = '<origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="1 0 0"/>'
REFUSED = {  # case: (text replaced, replacement, element named in the message)
    "branching tree": ("\n</robot>", BRANCH, "link 'l2': the tree branches here"),
    "revolute axis in the plane": (J2, '<origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="1 0 0"/>', "joint 'j2' axis"),
    "revolute axis -z": (J2, '<origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 -1"/>', "joint 'j2' axis"),
    "prismatic axis out of the plane": (
        J1,
        '<origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0.6 0.8"/>',
        "joint 'j1' axis",
    ),
    "roll": (
        '<origin xyz="1 0 0" rpy="0 0 0"/>',
        '<origin xyz="1 0 0" rpy="0.1 0 0"/>',
        "joint 'j3' axis: (0, 0, 1) (in the world (0, -0.0998334, 0.995004)) is not parallel to (0, 0, 1)",
    ),
    "floating joint": ('name="j1" type="prismatic"', 'name="j1" type="floating"', "joint 'j1' type"),
    "planar joint": ('name="j1" type="prismatic"', 'name="j1" type="planar"', "joint 'j1' type"),
    "mimic joint": (J2, J2 + '<mimic joint="j1"/>', "joint 'j2' mimic"),
    "centre of mass off the link": (
        '<origin xyz="0.5 0 0"/>',
        '<origin xyz="0.5 0.2 0"/>',
        "link 'l2' inertial origin",
    ),
    "moving link without mass": (
        '<link name="l3"><inertial><origin xyz="0.5 0 0"/><mass value="1"/>',
        '<link name="l3"><inertial><origin xyz="0.5 0 0"/><mass value="0"/>',
        "link 'l3'",
    ),
    "link fixed twice": (
        "\n</robot>",
        '<joint name="j5" type="fixed"><parent link="l1"/><child link="l3"/></joint></robot>',
        "joint 'j5'",
    ),
    "joint without parent": ('<parent link="l1"/>', "", "joint 'j2' parent: missing"),
    "a link off the chain": ('<link name="base"/>', '<link name="base"/><link name="stray"/>', "robot: 2 root links"),
    "broken XML": ("</robot>", "</robo>", "not well-formed XML"),
    "not a robot": (ARM, ARM.replace("robot", "sdf"), "<sdf>: the root element of a URDF must be <robot>"),
    "a DTD": ('<?xml version="1.0"?>', '<?xml version="1.0"?><!DOCTYPE robot [<!ENTITY a "1">]>', "DTD"),
    "unknown eectl attribute": (
        '<link name="base"/>',
        '<eectl plane="vertical" g="9"/><link name="base"/>',
        "eectl attribute 'g': unknown",
    ),
    "bad plane (a shared check)": ('<link name="base"/>', '<eectl plane="upright"/><link name="base"/>', "plane:"),
    "bad joint name (a shared check)": ('name="j3" type', 'name="j-3" type', "joints[3].name"),
    "revolute axes not parallel": (
        '<origin xyz="1 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>',
        '<origin xyz="1 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/>',
        "joint 'j3' axis: (0, 1, 0) is not parallel to (0, 0, 1)",
    ),
    "transmission of an unknown joint": (
        "\n</robot>",
        '<transmission name="t"><joint name="j9"/></transmission></robot>',
        "transmission 't' joint: no joint named 'j9' (moving joints: 'j1', 'j2', 'j3')",
    ),
    "transmission of a fixed joint": (
        "\n</robot>",
        '<transmission name="t"><joint name="tool"/></transmission></robot>',
        "transmission 't' joint: joint 'tool' is fixed",
    ),
    "transmission without a joint": (
        "\n</robot>",
        '<transmission name="t"><actuator name="m"/></transmission></robot>',
        "transmission 't': no <joint",
    ),
    "a transmission on every joint": (
        "\n</robot>",
        "".join(f'<transmission name="t{i}"><joint name="j{i}"/></transmission>' for i in (1, 2, 3)) + "</robot>",
        "transmission: every moving joint is actuated (m = n = 3)",
    ),
    "eectl inputs naming a fixed joint": (
        '<link name="base"/>',
        '<eectl inputs="j1 tool"/><link name="base"/>',
        "eectl inputs: joint 'tool' is fixed",
    ),
    "eectl inputs naming a joint twice": (
        '<link name="base"/>',
        '<eectl inputs="j1, j1"/><link name="base"/>',
        "eectl inputs: joint 'j1' is named twice",
    ),
    "eectl inputs empty": ('<link name="base"/>', '<eectl inputs=" , "/><link name="base"/>', "eectl inputs: expected"),
    "damping not a decimal": (
        J2,
        J2 + '<dynamics damping="0,1"/>',
        "joint 'j2' dynamics damping: '0,1' is not a decimal",
    ),
    "a URDF element in another namespace": (
        '<link name="l1">',
        '<link xmlns="urn:other" name="l1">',
        "joint 'j1' child: no link named 'l1'",
    ),
}


@pytest.fixture
def in_tmp(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    return tmp_path


def refused(result, path, element):
    """Exit 2 with one line on stderr naming the file and the element, and no traceback."""
    assert result.exit_code == 2, (result.stdout, result.stderr)
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"eectl: error: {path}: "), result.stderr
    assert element in lines[0] and "Traceback" not in result.stderr
    return lines[0]


@pytest.mark.parametrize("case", sorted(REFUSED))
def test_a_urdf_that_is_not_a_planar_chain_is_refused(case, in_tmp):
    old, new, element = REFUSED[case]
    assert old in ARM
    path = in_tmp / "arm.urdf"
    path.write_text(ARM.replace(old, new, 1))
    result = CliRunner().invoke(main, ["analyze", str(path), "--out", str(in_tmp / "out")])
    refused(result, path, element)
    assert not (in_tmp / "out").exists() and not (in_tmp / "cache").exists()


def test_the_template_of_the_refusals_is_accepted(in_tmp):
    (in_tmp / "arm.urdf").write_text(ARM)
    robot = load_robot(in_tmp / "arm.urdf")
    assert robot.coordinates == ("j1", "j2", "j3")
    assert [(float(j.link.length), float(j.link.com)) for j in robot.joints] == [(0, 0), (1, 0.5), (1, 0.5)]


# --- the bad-URDF corpus (issue 33): tests/data/bad_urdf, each file ARM wrong in one way ---------------

BAD = ROOT / "tests" / "data" / "bad_urdf"
BAD_EXPECTED = tomllib.loads((BAD / "expected.toml").read_text())


def test_every_bad_urdf_has_an_expectation():
    assert {p.name for p in BAD.iterdir()} - {"expected.toml"} == set(BAD_EXPECTED)


@pytest.mark.parametrize("name", sorted(BAD_EXPECTED))
def test_load_robot_refuses_each_bad_urdf(name):
    with pytest.raises(RobotFileError) as info:
        load_robot(BAD / name)
    expected, message = BAD_EXPECTED[name], str(info.value)
    assert info.value.key == expected["key"], message
    assert name in message and expected["word"] in message and len(message.splitlines()) == 1


@pytest.mark.parametrize("name", sorted(BAD_EXPECTED))
def test_analyze_refuses_each_bad_urdf(name, in_tmp, monkeypatch):
    monkeypatch.setenv("EECTL_CACHE_DIR", str(in_tmp / "cache"))
    result = CliRunner().invoke(main, ["analyze", str(BAD / name), "--out", "out"])
    refused(result, BAD / name, f"{BAD_EXPECTED[name]['key']}: ")
    assert not any(path.is_file() for path in in_tmp.rglob("*"))


@pytest.mark.parametrize(
    "name", ["nesting_past_256_hides_joint_4.urdf", "utf16_dtd_internal_entity.urdf", "mass_with_underscore.urdf"]
)
def test_analyze_refuses_a_bad_urdf_as_a_process(name, in_tmp):
    """What the runner cannot show: a parser's own output on stderr (lxml's recovery logged two lines)."""
    env = {**os.environ, "EECTL_CACHE_DIR": str(in_tmp / "cache")}
    done = subprocess.run(
        [sys.executable, "-m", "eectl", "analyze", str(BAD / name), "--out", "out"],
        capture_output=True,
        text=True,
        env=env,
        timeout=120,
    )
    assert done.returncode == 2 and done.stdout == "", (done.stdout, done.stderr)
    key, word = BAD_EXPECTED[name]["key"], BAD_EXPECTED[name]["word"]
    lines = done.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"eectl: error: {BAD / name}: {key}") and word in lines[0], lines
    assert list(in_tmp.iterdir()) == []


# --- what URDF allows is read as URDF means it (issue 33, item 3) ---------------------------------------


def _arm_table(robot):
    """What a robot read from ARM is made of: base, and per joint type, axis, range and link."""
    return [float(x) for x in robot.base], [
        (j.type, float(j.axis), j.range, *(float(getattr(j.link, k)) for k in ("mass", "length", "com", "inertia")))
        for j in robot.joints
    ]


URDF_DEFAULTS = {  # case: (text replaced, replacement): each is ARM as URDF's defaults read it
    "a fixed joint without <origin> (the identity)": (
        '<link name="base"/>',
        '<link name="world"/><joint name="mount" type="fixed"><parent link="world"/><child link="base"/></joint>'
        '<link name="base"/>',
    ),
    "an <origin> without rpy (0 0 0)": ('<origin xyz="1 0 0" rpy="0 0 0"/>', '<origin xyz="1 0 0"/>'),
    "an <origin> without xyz (0 0 0)": (
        '<parent link="l1"/><child link="l2"/><origin xyz="0 0 0" rpy="0 0 0"/>',
        '<parent link="l1"/><child link="l2"/><origin rpy="0 0 0"/>',
    ),
    "a prismatic joint without <axis> (1 0 0)": (J1, '<origin xyz="0 0 0" rpy="0 0 0"/>'),
    "an offset along the joint axes (the plane of motion is any z)": (
        '<origin xyz="1 0 0" rpy="0 0 0"/>',
        '<origin xyz="1 0 0.1" rpy="0 0 0"/>',
    ),
    "numbers in every form of a decimal": (
        '<origin xyz="1 0 0" rpy="0 0 0"/>',
        '<origin xyz=" +1.E0\t-.0\n0. " rpy="0e5  0.0E-3 -0"/>',
    ),
}


@pytest.mark.parametrize("case", sorted(URDF_DEFAULTS))
def test_urdf_defaults_and_decimal_forms_read_as_the_arm(case, in_tmp):
    old, new = URDF_DEFAULTS[case]
    (in_tmp / "arm.urdf").write_text(ARM)
    (in_tmp / "variant.urdf").write_text(ARM.replace(old, new, 1))
    assert _arm_table(load_robot(in_tmp / "variant.urdf")) == _arm_table(load_robot(in_tmp / "arm.urdf"))


def test_urdf_numbers_are_read_to_the_value_their_decimals_say(in_tmp):
    text = ARM.replace('<mass value="1"/>', '<mass value="2.5e-1"/>', 1).replace('izz="0.1"', 'izz=".0625"', 1)
    (in_tmp / "arm.urdf").write_text(text.replace('<origin xyz="1 0 0" rpy="0 0 0"/>', '<origin xyz="12.5E-1 0 0"/>'))
    robot = load_robot(in_tmp / "arm.urdf")
    assert [float(j.link.mass) for j in robot.joints] == [0.25, 1.0, 1.0]
    assert [float(j.link.inertia) for j in robot.joints] == [0.0, 0.0625, 0.1]
    assert [float(j.link.length) for j in robot.joints] == [0.0, 1.25, 1.0]


# --- nesting and size: the whole file or nothing (issue 33, items 1 and 3) ------------------------------

J4 = (
    '<joint name="j4" type="revolute"><parent link="tool"/><child link="l4"/><axis xyz="0 0 1"/></joint>'
    '<link name="l4"><inertial><origin xyz="0.5 0 0"/><mass value="1"/>'
    '<inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial></link>'
)


def four_joints_behind(depth: int) -> str:
    """ARM with a fourth joint after an extension element that takes the document ``depth`` levels deep."""
    nested = "<gazebo>" * (depth - 2) + "</gazebo>" * (depth - 2)  # inside <robot> and <link>
    return ARM.replace('<link name="tool"/>', f'<link name="tool">{nested}</link>{J4}')


def test_a_urdf_nested_to_the_limit_is_read_whole_and_one_level_more_is_refused(in_tmp):
    (in_tmp / "arm.urdf").write_text(four_joints_behind(MAX_DEPTH))
    assert load_robot(in_tmp / "arm.urdf").coordinates == ("j1", "j2", "j3", "j4")
    (in_tmp / "arm.urdf").write_text(four_joints_behind(MAX_DEPTH + 1))
    with pytest.raises(RobotFileError, match=f"nested deeper than {MAX_DEPTH} levels"):
        load_robot(in_tmp / "arm.urdf")


def test_a_urdf_of_5000_links_is_refused_by_the_joint_limit_before_it_is_built(in_tmp):
    links = "".join(
        f'<joint name="j{i}" type="revolute"><parent link="l{i}"/><child link="l{i + 1}"/></joint>'
        f'<link name="l{i + 1}"/>'
        for i in range(4999)
    )
    (in_tmp / "long.urdf").write_text(f'<robot name="long"><link name="l0"/>{links}</robot>')
    result = CliRunner().invoke(main, ["analyze", "long.urdf", "--out", "out"])
    line = refused(result, "long.urdf", "robot: ")
    assert line.endswith(f"4999 moving joints (revolute, continuous, prismatic): eectl analyses at most {MAX_JOINTS}")
    assert list(in_tmp.iterdir()) == [in_tmp / "long.urdf"]


def test_a_missing_urdf_file_is_refused(in_tmp):
    result = CliRunner().invoke(main, ["analyze", "absent.urdf", "--out", "out"])
    refused(result, "absent.urdf", "cannot read the file")


def test_a_urdf_is_read_by_one_parser_of_the_standard_library(in_tmp):
    """The file is parsed once (expat) and built from that tree: no second reader of the file is loaded."""
    (in_tmp / "arm.urdf").write_text(ARM)
    code = (
        "import sys; from eectl.model.robot import load_robot; robot = load_robot('arm.urdf'); "
        "print(robot.coordinates, sorted(m for m in ('yourdfpy', 'lxml', 'urdf_parser_py') if m in sys.modules))"
    )
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=120)
    assert done.stdout.strip() == "('j1', 'j2', 'j3') []", done.stderr


def test_export_urdf_refuses_an_explicit_model(in_tmp):
    path = ROOT / "robots" / "ppr_explicit.toml"
    refused(CliRunner().invoke(main, ["export-urdf", str(path)]), path, "explicit: an explicit model")
    assert list(in_tmp.iterdir()) == []


# --- the command line -----------------------------------------------------------------------------


def test_export_urdf_writes_name_urdf_a_chosen_file_or_stdout(in_tmp):
    ppr = ROOT / "robots" / "ppr.toml"
    expected = write_urdf(load_robot(ppr))
    result = CliRunner().invoke(main, ["export-urdf", str(ppr)])
    assert result.exit_code == 0 and (in_tmp / "ppr.urdf").read_text() == expected
    result = CliRunner().invoke(main, ["export-urdf", str(ppr), "--out", "sub/arm.urdf"])
    assert result.exit_code == 0 and (in_tmp / "sub" / "arm.urdf").read_text() == expected
    result = CliRunner().invoke(main, ["export-urdf", str(ppr), "--out", "-"])
    assert result.exit_code == 0 and result.stdout == expected
    result = CliRunner().invoke(main, ["export-urdf", str(ppr), "--out", "new/"])  # a folder not there yet
    assert result.exit_code == 0 and (in_tmp / "new" / "ppr.urdf").read_text() == expected
    assert sorted(p.name for p in in_tmp.iterdir()) == ["new", "ppr.urdf", "sub"]  # no temporary left


def test_analyze_a_urdf_gives_the_analysis_of_its_robot_file(in_tmp):
    """The whole pipeline from a URDF, in a fresh interpreter, against the robot file it came from."""
    ppr = ROOT / "robots" / "ppr.toml"
    urdf = exported(ppr, in_tmp)
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    done = subprocess.run(
        [sys.executable, "-m", "eectl", "analyze", str(urdf), "--grid", "21", "--out", "from_urdf"],
        capture_output=True,
        text=True,
        env=env,
        timeout=600,
    )
    assert done.returncode == 0, done.stderr
    result = CliRunner().invoke(main, ["analyze", str(ppr), "--grid", "21", "--out", "from_toml"])
    assert result.exit_code == 0, result.stderr
    a, b = (
        json.loads((in_tmp / folder / "analysis.json").read_text())["partitions"]
        for folder in ("from_urdf", "from_toml")
    )
    assert len(a) == len(b) == 3
    for x, y in zip(a, b):
        for key in ("passive", "active", "form", "assumption1"):
            assert x[key] == y[key], key
        for test in ("stlc", "brockett"):
            assert x[test]["verdict"] == y[test]["verdict"]
        assert x["stlc"]["fraction_holds"] == pytest.approx(y["stlc"]["fraction_holds"], abs=1e-12)
        assert x["stlc"]["fraction_singular"] == pytest.approx(y["stlc"]["fraction_singular"], abs=1e-12)
        assert x["brockett"]["necessary_condition_holds"] == y["brockett"]["necessary_condition_holds"]


# --- URDF as the field writes it (issue 32): Drake's acrobot, any plane, namespaces, actuation ---------

DRAKE_ACROBOT = ROOT / "tests" / "data" / "urdf" / "drake_acrobot.urdf"  # as Drake ships it (README beside it)


def test_drake_acrobot_reads_as_drake_reads_it():
    """Numbers from the file: axes +y, the upper link's centre 0.5 below the shoulder, the elbow 1 below,
    the lower link's centre 1 below the elbow, iyy = 0.083 and 0.33, a transmission on the elbow only.
    The plane (e1, e2, d) = (-x, +z, +y): the links hang along -e2, an offset of -pi/2 on the shoulder."""
    with pytest.warns(ModelNote, match="the damping of joints 'shoulder', 'elbow'"):
        robot = load_robot(DRAKE_ACROBOT)
    assert (robot.name, robot.coordinates, robot.plane, float(robot.gravity)) == (
        "Acrobot",
        ("shoulder", "elbow"),
        "vertical",
        9.81,
    )
    assert [float(x) for x in robot.base] == [0.0, 0.0]
    assert [(j.type, float(j.axis)) for j in robot.joints] == [("revolute", -math.pi / 2), ("revolute", 0.0)]
    links = [tuple(float(getattr(j.link, k)) for k in ("mass", "length", "com", "inertia")) for j in robot.joints]
    assert links == [(1.0, 1.0, 0.5, 0.083), (1.0, 0.0, 1.0, 0.33)]
    assert robot.actuation.kind == "joints" and robot.actuation.joints == ("elbow",)


def test_drake_acrobot_is_analysed_and_its_damping_named_once_on_stderr(in_tmp):
    result = CliRunner().invoke(main, ["analyze", str(DRAKE_ACROBOT), "--json", "--grid", "5", "--out", "out"])
    assert result.exit_code == 0, result.stderr
    assert json.loads(result.stdout)["inputs"] == ["tau_elbow"]  # --json: stdout is the document alone
    notes = [line for line in result.stderr.splitlines() if "not modelled" in line]
    assert notes == [
        f"eectl: {DRAKE_ACROBOT}: the damping of joints 'shoulder', 'elbow' (<dynamics>) is not modelled: "
        "eectl's joints have no friction"
    ]


def test_a_refused_urdf_with_damping_gets_one_line_only(in_tmp):
    """The note comes once the input is accepted: a name that load_robot refuses after the URDF is read."""
    (in_tmp / "acrobot.urdf").write_text(DRAKE_ACROBOT.read_text().replace('"elbow"', '"u1"'))
    result = CliRunner().invoke(main, ["analyze", "acrobot.urdf", "--out", "out"])
    line = refused(result, "acrobot.urdf", "joints[2].name")
    assert "reserved" in line and list(in_tmp.iterdir()) == [in_tmp / "acrobot.urdf"]


def _with_eectl(text, attributes):
    return text.replace('<link name="base"/>', f"<eectl {attributes}/>" + '<link name="base"/>', 1)


def _turned(text, rpy):
    """ARM hung from the world by a fixed joint turned by ``rpy``: the same robot in another plane."""
    mount = '<link name="world"/><joint name="mount" type="fixed"><parent link="world"/><child link="base"/>'
    return text.replace('<link name="base"/>', mount + f'<origin rpy="{rpy}"/></joint><link name="base"/>', 1)


@pytest.mark.parametrize("rpy", ["0.3 1.1 -0.4", "1.5707963267948966 0 0.7", "-2 0.5 3", "2.5 -0.2 1"])
def test_arm_in_any_plane_has_the_model_of_the_arm(rpy, in_tmp):
    """The plane's coordinates are eectl's choice, the model is not: stated horizontal, ARM turned into any
    plane has ARM's B(q), and its J(q) up to a turn of the plane (J1 = R J0: the same J'J)."""
    (in_tmp / "arm.urdf").write_text(ARM)
    (in_tmp / "turned.urdf").write_text(_with_eectl(_turned(ARM, rpy), 'plane="horizontal"'))
    B0, _, _, J0 = functions(load_robot(in_tmp / "arm.urdf"))
    B1, _, _, J1 = functions(load_robot(in_tmp / "turned.urdf"))
    rng = np.random.default_rng(3)
    for _ in range(5):
        args = (*rng.uniform(-2, 2, 3), *rng.uniform(-1, 1, 3))
        assert close(B1(*args)[0], B0(*args)[0], 1e-12)
        a, b = J0(*args)[0], J1(*args)[0]
        assert close(b.T @ b, a.T @ a, 1e-12)


def test_gravity_is_the_worlds_minus_z_in_the_plane(in_tmp):
    """ARM turned up into the x-z plane (roll pi/2: d = -y, e1 = x, e2 = z) is ARM in a vertical plane;
    tilted by a further roll, the plane holds cos(roll) of gravity along its e2 (the world's -z share)."""
    (in_tmp / "vertical.urdf").write_text(_with_eectl(ARM, 'plane="vertical"'))
    (in_tmp / "upright.urdf").write_text(_turned(ARM, f"{math.pi / 2!r} 0 0"))
    vertical, upright = load_robot(in_tmp / "vertical.urdf"), load_robot(in_tmp / "upright.urdf")
    assert upright.plane == "vertical" and float(upright.gravity) == 9.81
    assert _arm_table(upright) == pytest.approx(_arm_table(vertical), abs=1e-15)
    (in_tmp / "tilted.urdf").write_text(_turned(ARM, f"{math.pi / 2 - 0.3!r} 0 0"))
    tilted = load_robot(in_tmp / "tilted.urdf")
    assert tilted.plane == "vertical" and float(tilted.gravity) == pytest.approx(9.81 * math.cos(0.3), rel=1e-15)
    (in_tmp / "flat.urdf").write_text(_turned(ARM, "0 0 0.5"))
    assert load_robot(in_tmp / "flat.urdf").plane == "horizontal"


SLIDERS = """<robot name="sliders">
  <joint name="a" type="prismatic"><parent link="world"/><child link="l1"/><axis xyz="{}"/></joint>
  <link name="l1">{MASS}</link>
  <joint name="b" type="prismatic"><parent link="l1"/><child link="l2"/><axis xyz="{}"/></joint>
  <link name="l2">{MASS}</link>
  <joint name="c" type="prismatic"><parent link="l2"/><child link="l3"/><axis xyz="{}"/></joint>
  <link name="l3">{MASS}</link>
</robot>"""


@pytest.mark.parametrize(
    "axes, plane, directions",
    [  # a chain of sliders: its plane from its axes, e1 along +x (+y in the y-z plane), e2 up
        (("1 0 0", "0 0 1", "1 0 1"), "vertical", (0, math.pi / 2, math.pi / 4)),  # x-z plane
        (("0 1 0", "0 0 -1", "0 -1 0"), "vertical", (0, -math.pi / 2, math.pi)),  # y-z plane
        (("0 0 1", "0 0 1", "0 0 1"), "vertical", (math.pi / 2,) * 3),  # one vertical line: the x-z plane
        (("1 0 0", "0 1 0", "1 1 0"), "horizontal", (0, math.pi / 2, math.pi / 4)),
    ],
)
def test_a_chain_of_sliders_finds_its_plane(axes, plane, directions, in_tmp):
    mass = '<inertial><mass value="1"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial>'
    (in_tmp / "sliders.urdf").write_text(SLIDERS.replace("{MASS}", mass).format(*axes))
    robot = load_robot(in_tmp / "sliders.urdf")
    assert robot.plane == plane
    assert [float(j.axis) for j in robot.joints] == pytest.approx(directions, abs=1e-15)


NAMESPACES = {  # case: ARM written with namespaces and extensions its readers ignore
    "a default namespace, prefixed attributes": (
        '<robot name="arm">',
        '<robot xmlns="https://drake.mit.edu" xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" '
        'xsi:schemaLocation="https://drake.mit.edu drakeURDF.xsd" name="arm">',
    ),
    "an extension namespace's elements, an undeclared prefix": (
        '<link name="base"/>',
        '<link name="base"/><drake:joint xmlns:drake="http://drake.mit.edu" name="x" type="planar">'
        '<drake:parent link="base"/></drake:joint><gz:link name="l9"/><frame name="hand" link="l3"/>',
    ),
}


@pytest.mark.parametrize("case", sorted(NAMESPACES))
def test_namespaces_and_extensions_are_read_as_urdf_readers_read_them(case, in_tmp):
    old, new = NAMESPACES[case]
    (in_tmp / "arm.urdf").write_text(ARM)
    (in_tmp / "variant.urdf").write_text(ARM.replace(old, new, 1))
    assert _arm_table(load_robot(in_tmp / "variant.urdf")) == _arm_table(load_robot(in_tmp / "arm.urdf"))


def test_a_prefixed_urdf_is_read_by_local_names(in_tmp):
    prefixed = re.sub(r"<(/?)(robot|link|joint|parent|child|origin|axis|inertial|mass|inertia)\b", r"<\1u:\2", ARM)
    prefixed = prefixed.replace("<u:robot ", '<u:robot xmlns:u="urn:urdf" ', 1)
    (in_tmp / "arm.urdf").write_text(ARM)
    (in_tmp / "prefixed.urdf").write_text(prefixed)
    assert _arm_table(load_robot(in_tmp / "prefixed.urdf")) == _arm_table(load_robot(in_tmp / "arm.urdf"))


def _efforts(text, efforts):
    """ARM with ``<limit effort=...>`` on its joints (None: no limit)."""
    for joint, effort in zip(("j1", "j2", "j3"), efforts):
        if effort is not None:
            limit = f'<limit lower="-1" upper="1" effort="{effort}" velocity="1"/>'
            text = re.sub(rf'(<joint name="{joint}" type="[a-z]+">)', rf"\1{limit}", text, count=1)
    return text


TRANSMISSION = (
    '<transmission name="t"><type>SimpleTransmission</type><joint name="{}"/><actuator name="m"/></transmission>'
)
ACTUATION = {  # case: (ARM changed by, the inputs read); in the order of the spec
    "eectl inputs before transmissions": (
        lambda t: _with_eectl(t, 'inputs="j3,j1"').replace("\n</robot>", TRANSMISSION.format("j2") + "</robot>"),
        ("joints", ("j1", "j3")),
    ),
    "eectl inputs tip-wrench": (  # ARM with a fourth joint: m = 3 < n
        lambda t: _with_eectl(t, 'inputs=" tip-wrench "').replace('<link name="tool"/>', '<link name="tool"/>' + J4),
        ("tip-wrench", ()),
    ),
    "eectl inputs tip-force over transmissions": (
        lambda t: _with_eectl(t, 'inputs="tip-force"').replace("\n</robot>", TRANSMISSION.format("j2") + "</robot>"),
        ("tip-force", ()),
    ),
    "transmissions before efforts": (
        lambda t: _efforts(t, (0, 0, 5)).replace("\n</robot>", TRANSMISSION.format("j2") + "</robot>"),
        ("joints", ("j2",)),
    ),
    "effort 0 on some joints: the others": (lambda t: _efforts(t, (5, 0, None)), ("joints", ("j1", "j3"))),
    "effort 0 on every joint: the tip force": (lambda t: _efforts(t, (0, 0, 0)), ("tip-force", ())),
    "nothing: the tip force": (lambda t: t, ("tip-force", ())),
}


@pytest.mark.parametrize("case", sorted(ACTUATION))
def test_actuation_is_read_in_the_order_of_the_spec(case, in_tmp):
    change, expected = ACTUATION[case]
    (in_tmp / "arm.urdf").write_text(change(ARM))
    actuation = load_robot(in_tmp / "arm.urdf").actuation
    assert (actuation.kind, actuation.joints) == expected
