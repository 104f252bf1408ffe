"""URDF in and out: a planar serial chain read from URDF, and a robot file's chain written as URDF.

:func:`urdf_table` turns the bytes of a URDF file (parsed by yourdfpy, the
``urdf`` extra) into the table a robot file parses to, which
:func:`eectl.robot.load_robot` then validates as it validates TOML.
:func:`write_urdf` writes a chain (``[[joints]]``) as URDF.

Conventions (the README's "URDF" section says the same):

- The chain lies in the plane z = 0 of the root link, which is the world.
  Every joint origin has z = 0 and turns about z only (roll = pitch = 0);
  revolute joints turn about +z (an axis -z is refused: the coordinate would
  turn clockwise); prismatic joints slide in the plane.  ``continuous`` joints
  are revolute joints with the default range.
- Fixed joints are merged: links fixed to the root link do not move (their
  inertia is ignored, their offsets place the first joint); a link fixed to a
  moving link adds its inertia to it.  The end effector is the origin of the
  last link of the chain (e.g. a ``tool`` link on a trailing fixed joint).
- A link's frame may be turned against the URDF link frame (the turn goes into
  the revolute ``axis`` offsets), so a joint origin off the parent link's x axis
  is accepted where the format can express it: the next joint and the centre of
  mass of a link must lie on one line through its joint (for a link moved by a
  prismatic joint, on the line of the previous link's x axis, which it keeps).
- ``izz`` of the inertia tensor turned by the inertial origin (the moment about
  the normal through the centre of mass) is ``link.inertia``; the inertial origin
  must have z = 0.  A ``<limit>`` with both ``lower`` and ``upper`` gives ``range``.
- URDF has no gravity: an optional element ``<eectl plane="vertical" gravity="9.81"/>``
  under ``<robot>`` (eectl's extension, ignored by other readers) gives ``plane``,
  ``gravity``, ``title`` and ``source``; without it the plane is horizontal.

Refused, with the element named: a file that is not well-formed XML or has a
DTD, a root other than ``<robot>``, floating or planar joints, mimic joints, a
branching tree or links not connected to the root, an axis or origin out of the
plane, a moving link without mass, geometry the format cannot express.
"""

from __future__ import annotations

import io
import math
import xml.etree.ElementTree as ElementTree
from dataclasses import dataclass

import numpy
import sympy

from eectl.errors import RobotFileError

#: Largest |z|, |sin| of a tilt, or distance off a line (m) read as zero: URDF numbers are decimal text.
TOLERANCE = 1e-12
_EXTENSION = "eectl"
_EXTENSION_ATTRIBUTES = ("plane", "gravity", "title", "source")
_MOVING = ("revolute", "continuous", "prismatic")
#: Names of the links that ``write_urdf`` adds (and of its fixed joint "end-effector-joint", no coordinate name).
BASE_LINK, TIP = "base", "end-effector"


@dataclass(frozen=True)
class _Planar:
    """A rigid motion of the plane: turn by ``angle``, then move by (x, y)."""

    x: float = 0.0
    y: float = 0.0
    angle: float = 0.0

    def apply(self, x: float, y: float) -> tuple[float, float]:
        c, s = math.cos(self.angle), math.sin(self.angle)
        return self.x + c * x - s * y, self.y + s * x + c * y

    def then(self, other: _Planar) -> _Planar:
        """This motion followed by ``other`` expressed in the moved frame."""
        return _Planar(*self.apply(other.x, other.y), self.angle + other.angle)


@dataclass(frozen=True)
class _Body:
    """The mass, centre of mass (x, y) and central moment about the normal of a rigid set of links."""

    mass: float
    com: tuple[float, float]
    izz: float


@dataclass(frozen=True)
class _Reader:
    """The URDF file being read: every refusal names the file and the element."""

    path: str

    def error(self, element: str, problem: str) -> RobotFileError:
        return RobotFileError(self.path, element, problem)

    def planar(self, matrix, element: str) -> _Planar:
        """A 4x4 transform that must keep the plane z = 0: no z offset, a turn about z only."""
        matrix = numpy.asarray(matrix, dtype=float)
        if not numpy.isfinite(matrix).all():
            raise self.error(element, "not a finite number")
        if abs(matrix[2, 3]) > TOLERANCE:
            raise self.error(element, f"z = {matrix[2, 3]:g}: the chain must lie in the plane z = 0")
        tilt = max(numpy.abs(matrix[:2, 2]).max(), numpy.abs(matrix[2, :2]).max())
        if tilt > TOLERANCE or matrix[2, 2] < 0:
            raise self.error(element, "turns out of the plane (roll and pitch must be 0)")
        return _Planar(float(matrix[0, 3]), float(matrix[1, 3]), math.atan2(matrix[1, 0], matrix[0, 0]))


def urdf_table(raw: bytes, path: str) -> dict:
    """The robot-file table of a URDF planar serial chain; RobotFileError naming the element otherwise.

    Parameters
    ----------
    raw : bytes
        The file's content.
    path : str
        The file's name, for messages.
    """
    try:
        import yourdfpy
    except ImportError:
        raise RobotFileError(path, "", "reading URDF needs the urdf extra: pip install 'eectl[urdf]'") from None
    reader = _Reader(path)
    root = _parse_xml(reader, raw)
    try:
        robot = yourdfpy.URDF.load(io.BytesIO(raw), build_scene_graph=False, load_meshes=False).robot
    except (KeyError, AttributeError, ValueError, TypeError, IndexError) as exc:
        raise reader.error("", f"not a URDF that yourdfpy can read ({type(exc).__name__}: {exc})") from None
    chain = _chain(reader, robot)
    table = {"name": robot.name, **_extension(reader, root)}
    table.update(_joints(reader, robot, chain))
    return table


def _parse_xml(reader: _Reader, raw: bytes) -> ElementTree.Element:
    """The XML root, checked well-formed (yourdfpy would recover from broken XML) and free of DTDs."""
    if b"<!DOCTYPE" in raw or b"<!ENTITY" in raw:
        raise reader.error("", "a DTD or entity declaration: eectl reads URDF without them")
    try:
        root = ElementTree.fromstring(raw)
    except ElementTree.ParseError as exc:
        raise reader.error("", f"not well-formed XML ({exc})") from None
    if root.tag != "robot":
        raise reader.error(f"<{root.tag}>", "the root element of a URDF must be <robot>")
    if "name" not in root.attrib:
        raise reader.error("robot", "missing attribute 'name'")
    for tag in ("link", "joint"):
        for element in root.findall(tag):
            if not element.get("name"):
                raise reader.error(tag, "an element without a 'name' attribute")
    for joint in root.findall("joint"):  # what yourdfpy would stumble over without saying where
        where = f"joint '{joint.get('name')}'"
        if joint.get("type") is None:
            raise reader.error(where, "missing attribute 'type'")
        for role in ("parent", "child"):
            element = joint.find(role)
            if element is None or element.get("link") is None:
                raise reader.error(f"{where} {role}", f'missing <{role} link="..."/>')
    return root


def _extension(reader: _Reader, root: ElementTree.Element) -> dict:
    """``plane``, ``gravity``, ``title`` and ``source`` from the optional ``<eectl>`` element."""
    elements = root.findall(_EXTENSION)
    if len(elements) > 1:
        raise reader.error(_EXTENSION, f"{len(elements)} <{_EXTENSION}> elements: give at most one")
    if not elements:
        return {}
    attributes = dict(elements[0].attrib)
    for name in attributes:
        if name not in _EXTENSION_ATTRIBUTES:
            raise reader.error(
                f"{_EXTENSION} attribute '{name}'", f"unknown (known: {', '.join(_EXTENSION_ATTRIBUTES)})"
            )
    if "gravity" in attributes:
        try:
            attributes["gravity"] = float(attributes["gravity"])
        except ValueError:
            raise reader.error(
                f"{_EXTENSION} attribute 'gravity'", f"{attributes['gravity']!r} is not a number"
            ) from None
    return attributes


def _chain(reader: _Reader, robot) -> list:
    """The joints from the root link to the leaf, checked to form one serial chain."""
    links = {}
    for link in robot.links:
        if link.name in links:
            raise reader.error(f"link '{link.name}'", "defined twice")
        links[link.name] = link
    children, parent_joint, names = {}, {}, set()
    for joint in robot.joints:
        where = f"joint '{joint.name}'"
        if joint.name in names:
            raise reader.error(where, "defined twice")
        names.add(joint.name)
        for role, link in (("parent", joint.parent), ("child", joint.child)):
            if link not in links:
                raise reader.error(f"{where} {role}", f"no link named {link!r}")
        if joint.child in parent_joint:
            raise reader.error(
                where,
                f"link '{joint.child}' is already the child of joint '{parent_joint[joint.child].name}' "
                "(in a serial chain a link has one parent)",
            )
        parent_joint[joint.child] = joint
        children.setdefault(joint.parent, []).append(joint)
    roots = [name for name in links if name not in parent_joint]
    if len(roots) != 1:
        problem = (
            "no root link (the joints form a loop)"
            if not roots
            else f"{len(roots)} root links ({', '.join(roots)}): a serial chain has one"
        )
        raise reader.error("robot", problem)
    chain, link = [], roots[0]
    while link in children:
        if len(children[link]) > 1:
            branches = ", ".join(f"'{j.name}'" for j in children[link])
            raise reader.error(
                f"link '{link}'", f"the tree branches here (joints {branches}): eectl reads serial chains"
            )
        chain.append(children[link][0])
        link = children[link][0].child
    if len(chain) != len(robot.joints):
        on_chain = {j.name for j in chain}
        stray = next(j for j in robot.joints if j.name not in on_chain)
        raise reader.error(f"joint '{stray.name}'", f"not on the chain from the root link '{roots[0]}'")
    return chain


def _joints(reader: _Reader, robot, chain: list) -> dict:
    """``base`` and ``joints`` of the table (see the module docstring for the mapping)."""
    links = {link.name: link for link in robot.links}
    placement, moving = _Planar(), []  # placement: the current link's frame in the last moving link's frame
    bodies = [[]]  # per moving link (after the first entry, the links fixed to the world): (link, placement)
    for joint in chain:
        where = f"joint '{joint.name}'"
        if joint.type not in (*_MOVING, "fixed"):
            raise reader.error(
                f"{where} type",
                f"{joint.type!r} joints are not accepted "
                "(a planar serial chain has revolute, continuous, prismatic and fixed joints)",
            )
        if joint.mimic is not None:
            raise reader.error(f"{where} mimic", "mimic joints are not accepted: every joint is a coordinate")
        origin = reader.planar(joint.origin, f"{where} origin")
        if joint.type == "fixed":
            placement = placement.then(origin)
            bodies[-1].append((links[joint.child], placement))
        else:
            moving.append((joint, placement.then(origin)))
            placement = _Planar()
            bodies.append([(links[joint.child], placement)])
    if not moving:
        raise reader.error("robot", "no revolute, continuous or prismatic joint")
    tip = placement  # the last link of the chain, in the last moving link's frame
    masses = [_body(reader, parts, joint.name) for parts, (joint, _) in zip(bodies[1:], moving)]
    base = moving[0][1]
    tables, turn = [], 0.0  # turn: angle of the robot-file link frame against the URDF link frame (0: the world)
    for i, ((joint, origin), body) in enumerate(zip(moving, masses)):
        where = f"joint '{joint.name}'"
        after = moving[i + 1][1] if i + 1 < len(moving) else tip
        next_where = f"joint '{moving[i + 1][0].name}' origin" if i + 1 < len(moving) else "the end effector"
        if joint.type == "prismatic":
            direction = _in_plane_axis(reader, joint, where)
            axis = origin.angle + direction - turn
            turn = turn - origin.angle  # the link keeps the previous link's orientation
        else:
            _check_normal_axis(reader, joint, where)
            new_turn = _link_turn((after.x, after.y), body.com)
            axis = origin.angle + new_turn - turn
            turn = new_turn
        length = _on_line(reader, (after.x, after.y), turn, next_where, joint)
        com = _on_line(reader, body.com, turn, f"link '{joint.child}' inertial origin", joint)
        table = {
            "name": joint.name,
            "type": "prismatic" if joint.type == "prismatic" else "revolute",
            "axis": math.remainder(axis, math.tau),
            "link": {"mass": body.mass, "length": length, "com": com, "inertia": body.izz},
        }
        limit = joint.limit
        if joint.type != "continuous" and limit is not None and limit.lower is not None and limit.upper is not None:
            table["range"] = [limit.lower, limit.upper]
        tables.append(table)
    return {"base": [base.x, base.y], "joints": tables}


def _check_normal_axis(reader: _Reader, joint, where: str) -> None:
    axis = _unit_axis(reader, joint, where)
    if abs(axis[0]) > TOLERANCE or abs(axis[1]) > TOLERANCE:
        raise reader.error(
            f"{where} axis", f"{_vector(joint.axis)} is not normal to the plane: a revolute joint turns about z"
        )
    if axis[2] < 0:
        raise reader.error(
            f"{where} axis",
            f"{_vector(joint.axis)} turns clockwise: eectl's joint angles turn about +z; "
            "use axis 0 0 1 and negate the coordinate and its limits",
        )


def _in_plane_axis(reader: _Reader, joint, where: str) -> float:
    """The sliding direction of a prismatic joint, as an angle in its joint frame."""
    axis = _unit_axis(reader, joint, where)
    if abs(axis[2]) > TOLERANCE:
        raise reader.error(
            f"{where} axis", f"{_vector(joint.axis)} is not in the plane: a prismatic joint slides in z = 0"
        )
    return math.atan2(axis[1], axis[0])


def _unit_axis(reader: _Reader, joint, where: str):
    axis = numpy.asarray(joint.axis, dtype=float)
    norm = float(numpy.linalg.norm(axis)) if axis.shape == (3,) else math.nan
    if not math.isfinite(norm) or norm == 0:
        raise reader.error(f"{where} axis", f"{_vector(joint.axis)} is not a direction (three numbers, not all 0)")
    return axis / norm


def _link_turn(after: tuple[float, float], com: tuple[float, float]) -> float:
    """The turn of a revolute link's frame that puts the next joint and the centre of mass on its x axis.

    0 when both already lie on the URDF link's x axis (the usual case, and the
    round trip of ``write_urdf``); else the direction of the next joint, or of
    the centre of mass if the next joint is at the joint itself.
    """
    if abs(after[1]) <= TOLERANCE and abs(com[1]) <= TOLERANCE:
        return 0.0
    point = after if math.hypot(*after) > TOLERANCE else com
    return math.atan2(point[1], point[0])


def _on_line(reader: _Reader, point: tuple[float, float], turn: float, element: str, joint) -> float:
    """The distance of ``point`` (URDF link frame) along the robot-file link's x axis; refused off it."""
    c, s = math.cos(turn), math.sin(turn)
    along, across = c * point[0] + s * point[1], -s * point[0] + c * point[1]
    if abs(across) > TOLERANCE * max(1.0, abs(along)):
        line = (
            f"the x axis of link '{joint.child}' (a prismatic joint keeps the previous link's orientation)"
            if joint.type == "prismatic"
            else f"the line of link '{joint.child}' from joint '{joint.name}' to the next joint"
        )
        raise reader.error(
            element,
            f"{across:.3g} m off {line}: the robot format puts a link's next joint "
            "and centre of mass on one line through its joint",
        )
    return along


def _body(reader: _Reader, parts, joint_name: str) -> _Body:
    """The links moved rigidly by one joint, as one body in the frame of the first of them."""
    pieces = []
    for link, placement in parts:
        inertial = link.inertial
        if inertial is None or not inertial.mass:
            continue
        where = f"link '{link.name}' inertial"
        if inertial.mass < 0:
            raise reader.error(f"{where} mass", f"negative mass ({inertial.mass:g})")
        if inertial.inertia is None:
            raise reader.error(where, "no <inertia>")
        frame = numpy.eye(4) if inertial.origin is None else numpy.asarray(inertial.origin, dtype=float)
        if not (
            numpy.isfinite(frame).all() and numpy.isfinite(inertial.inertia).all() and math.isfinite(inertial.mass)
        ):
            raise reader.error(where, "not a finite number")
        if abs(frame[2, 3]) > TOLERANCE:
            raise reader.error(f"{where} origin", f"z = {frame[2, 3]:g}: the chain must lie in the plane z = 0")
        turned = frame[:3, :3] @ numpy.asarray(inertial.inertia, dtype=float) @ frame[:3, :3].T
        com = placement.apply(float(frame[0, 3]), float(frame[1, 3]))
        pieces.append(_Body(float(inertial.mass), com, float(turned[2, 2])))
    if not pieces:
        raise reader.error(
            f"link '{parts[0][0].name}'",
            f"no <inertial> with a positive <mass>: eectl needs the mass "
            f"of every link that moves (joint '{joint_name}')",
        )
    if len(pieces) == 1:
        return pieces[0]
    mass = sum(p.mass for p in pieces)
    com = tuple(sum(p.mass * p.com[k] for p in pieces) / mass for k in range(2))
    izz = sum(p.izz + p.mass * ((p.com[0] - com[0]) ** 2 + (p.com[1] - com[1]) ** 2) for p in pieces)
    return _Body(mass, com, izz)


def _vector(values) -> str:
    return "(" + ", ".join(f"{float(v):g}" for v in values) + ")"


# ------------------------------------------------------------------------------------------ writing


def write_urdf(robot) -> str:
    """The URDF text of a robot's chain, numbers evaluated with the parameter values.

    Parameters
    ----------
    robot : eectl.robot.Robot
        A chain (``[[joints]]``); an explicit model is refused (RobotFileError).

    Returns
    -------
    str
        A URDF with a root link ``base`` (the world), one link per joint named
        ``link_<coordinate>``, a link ``end-effector`` fixed at the tip,
        and the ``<eectl>`` element with the plane and gravity.  Read back by
        :func:`urdf_table`, it gives the same chain up to rounding in the last digit.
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

    root = ElementTree.Element("robot", name=robot.name)
    extension = {"plane": robot.plane, "gravity": repr(number(robot.gravity)), "title": robot.title}
    ElementTree.SubElement(root, _EXTENSION, extension | ({"source": robot.source} if robot.source else {}))
    ElementTree.SubElement(root, "link", name=BASE_LINK)
    parent, offset = BASE_LINK, (number(robot.base[0]), number(robot.base[1]))
    for joint in robot.joints:
        link, axis = f"link_{joint.name}", number(joint.axis)
        element = ElementTree.SubElement(root, "joint", name=joint.name, type=joint.type)
        ElementTree.SubElement(element, "parent", link=parent)
        ElementTree.SubElement(element, "child", link=link)
        if joint.type == "revolute":
            _origin(element, offset, axis)
            ElementTree.SubElement(element, "axis", xyz="0 0 1")
        else:  # the joint frame keeps the previous link's orientation and slides along `axis` in it
            _origin(element, offset, 0.0)
            ElementTree.SubElement(element, "axis", xyz=f"{math.cos(axis)!r} {math.sin(axis)!r} 0")
        ElementTree.SubElement(
            element, "limit", lower=repr(joint.range[0]), upper=repr(joint.range[1]), effort="0", velocity="0"
        )
        _link(root, link, number(joint.link.mass), number(joint.link.com), number(joint.link.inertia))
        parent, offset = link, (number(joint.link.length), 0.0)
    element = ElementTree.SubElement(root, "joint", name=f"{TIP}-joint", type="fixed")
    ElementTree.SubElement(element, "parent", link=parent)
    ElementTree.SubElement(element, "child", link=TIP)
    _origin(element, offset, 0.0)
    ElementTree.SubElement(root, "link", name=TIP)
    ElementTree.indent(root)
    return '<?xml version="1.0"?>\n' + ElementTree.tostring(root, encoding="unicode") + "\n"


def _origin(parent: ElementTree.Element, xy: tuple[float, float], yaw: float) -> None:
    ElementTree.SubElement(parent, "origin", xyz=f"{xy[0]!r} {xy[1]!r} 0", rpy=f"0 0 {yaw!r}")


def _link(root: ElementTree.Element, name: str, mass: float, com: float, izz: float) -> None:
    """A link with its inertial; ixx = iyy = izz/2, as for a lamina in the plane (only izz matters here)."""
    inertial = ElementTree.SubElement(ElementTree.SubElement(root, "link", name=name), "inertial")
    ElementTree.SubElement(inertial, "origin", xyz=f"{com!r} 0 0", rpy="0 0 0")
    ElementTree.SubElement(inertial, "mass", value=repr(mass))
    ElementTree.SubElement(
        inertial, "inertia", ixx=repr(izz / 2), ixy="0", ixz="0", iyy=repr(izz / 2), iyz="0", izz=repr(izz)
    )
