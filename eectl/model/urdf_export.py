"""URDF out: a robot file's chain written as URDF, which `eectl.model.urdf` reads back as the same robot."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ElementTree

import numpy
import sympy

from eectl.errors import RobotFileError
from eectl.model.urdf import EXTENSION, X, Y, Z

#: Names of the links that ``write_urdf`` adds (and of its fixed joint "end-effector-joint", no coordinate name).
BASE_LINK, TIP = "base", "end-effector"
#: ``effort`` that ``write_urdf`` gives an actuated joint's ``<limit>``: eectl bounds no input, and
#: URDF requires a number; 10^6 is the largest magnitude a robot file holds.
ACTUATED_EFFORT = 1e6


def write_urdf(robot) -> str:
    """The URDF text of a robot's chain, numbers evaluated with the parameter values.

    Parameters
    ----------
    robot : eectl.model.robot.Robot
        A chain (``[[joints]]``); an explicit model is refused (RobotFileError).

    Returns
    -------
    str
        A URDF with a root link ``base`` (the world), one link per joint named
        ``link_<coordinate>``, a link ``end-effector`` fixed at the tip, the
        ``<eectl>`` element with the plane and gravity, and the actuation: a
        ``<transmission>`` per actuated joint (the others with ``effort="0"``) or
        ``<eectl inputs="tip-wrench">``.  A horizontal robot moves in the plane
        z = 0 of the world; a vertical one in the x-z plane (its y along the world's
        +z, its joints turning about -y), so that URDF's gravity, the world's -z,
        is the robot's.  Read back by :func:`urdf_table`, it gives the same robot
        up to rounding in the last digit.
    """
    if robot.joints is None:
        raise RobotFileError(
            robot.path,
            "explicit",
            "an explicit model has no links and joints to write as URDF (export-urdf writes [[joints]] chains)",
        )
    values = robot.parameter_values

    def number(expr) -> float:
        return float(sympy.N(sympy.sympify(expr).xreplace(values), 30))

    plane = _VERTICAL if robot.plane == "vertical" else _HORIZONTAL
    actuated = robot.actuation.joints if robot.actuation.kind == "joints" else ()
    root = ElementTree.Element("robot", name=robot.name)
    extension = {"plane": robot.plane, "gravity": repr(number(robot.gravity)), "title": robot.title}
    extension |= {"source": robot.source} if robot.source else {}
    extension |= {"inputs": robot.actuation.kind} if robot.actuation.kind == "tip-wrench" else {}
    ElementTree.SubElement(root, EXTENSION, extension)
    ElementTree.SubElement(root, "link", name=BASE_LINK)
    parent, offset = BASE_LINK, (number(robot.base[0]), number(robot.base[1]))
    for joint in robot.joints:
        link, axis = f"link_{joint.name}", number(joint.axis)
        element = ElementTree.SubElement(root, "joint", name=joint.name, type=joint.type)
        ElementTree.SubElement(element, "parent", link=parent)
        ElementTree.SubElement(element, "child", link=link)
        if joint.type == "revolute":
            _origin(element, plane, offset, axis)
            ElementTree.SubElement(element, "axis", xyz=_xyz(plane[2]))
        else:  # the joint frame keeps the previous link's orientation and slides along `axis` in it
            _origin(element, plane, offset, 0.0)
            ElementTree.SubElement(element, "axis", xyz=_xyz(math.cos(axis) * plane[0] + math.sin(axis) * plane[1]))
        effort = repr(ACTUATED_EFFORT) if joint.name in actuated else "0"
        ElementTree.SubElement(
            element, "limit", lower=repr(joint.range[0]), upper=repr(joint.range[1]), effort=effort, velocity="0"
        )
        _link(root, link, plane, number(joint.link.mass), number(joint.link.com), number(joint.link.inertia))
        parent, offset = link, (number(joint.link.length), 0.0)
    element = ElementTree.SubElement(root, "joint", name=f"{TIP}-joint", type="fixed")
    ElementTree.SubElement(element, "parent", link=parent)
    ElementTree.SubElement(element, "child", link=TIP)
    _origin(element, plane, offset, 0.0)
    ElementTree.SubElement(root, "link", name=TIP)
    for name in actuated:
        _transmission(root, name)
    ElementTree.indent(root)
    return '<?xml version="1.0"?>\n' + ElementTree.tostring(root, encoding="unicode") + "\n"


#: The world directions of a robot file's x, y and of the normal its joints turn about (e1, e2, d).
_HORIZONTAL = numpy.eye(3)
_VERTICAL = numpy.array([X, Z, -Y])


def _xyz(vector) -> str:
    return " ".join(repr(float(v) + 0.0) for v in vector)  # + 0.0: no "-0.0"


def _origin(parent: ElementTree.Element, plane: numpy.ndarray, xy: tuple[float, float], turn: float) -> None:
    """An ``<origin>`` at the plane point ``xy``, turned by ``turn`` about the plane's normal."""
    rpy = f"0 0 {turn!r}" if plane is _HORIZONTAL else f"0 {-turn + 0.0!r} 0"  # about -y: a pitch of -turn
    ElementTree.SubElement(parent, "origin", xyz=_xyz(xy[0] * plane[0] + xy[1] * plane[1]), rpy=rpy)


def _link(root: ElementTree.Element, name: str, plane: numpy.ndarray, mass: float, com: float, inertia: float):
    """A link with its inertial; the moment about the normal is ``inertia``, the two others half of it,
    as for a lamina in the plane (only the first matters here)."""
    inertial = ElementTree.SubElement(ElementTree.SubElement(root, "link", name=name), "inertial")
    ElementTree.SubElement(inertial, "origin", xyz=f"{com!r} 0 0", rpy="0 0 0")
    ElementTree.SubElement(inertial, "mass", value=repr(mass))
    moments = {"ixx": inertia / 2, "iyy": inertia / 2, "izz": inertia / 2}
    moments["iyy" if plane is _VERTICAL else "izz"] = inertia
    ElementTree.SubElement(
        inertial,
        "inertia",
        ixx=repr(moments["ixx"]),
        ixy="0",
        ixz="0",
        iyy=repr(moments["iyy"]),
        iyz="0",
        izz=repr(moments["izz"]),
    )


def _transmission(root: ElementTree.Element, joint: str) -> None:
    """A ROS transmission that drives ``joint`` by a motor of its own (the input ``tau_<joint>``)."""
    element = ElementTree.SubElement(root, "transmission", name=f"{joint}_transmission")
    ElementTree.SubElement(element, "type").text = "transmission_interface/SimpleTransmission"
    driven = ElementTree.SubElement(element, "joint", name=joint)
    ElementTree.SubElement(driven, "hardwareInterface").text = "hardware_interface/EffortJointInterface"
    motor = ElementTree.SubElement(element, "actuator", name=f"{joint}_motor")
    ElementTree.SubElement(motor, "mechanicalReduction").text = "1"
