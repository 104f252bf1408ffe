"""URDF in and out: a planar serial chain read from URDF, and a robot file's chain written as URDF.

:func:`urdf_table` turns the bytes of a URDF file into the table a robot file
parses to, which :func:`eectl.model.robot.load_robot` then validates as it validates
TOML.  :func:`write_urdf` writes a chain (``[[joints]]``) as URDF.

Reading: the file is parsed once, by expat, and the table is built from that
tree (no second parser that could read the file otherwise).  A DTD or entity
declaration is refused as the parser meets it, in any encoding; elements nested
deeper than `MAX_DEPTH` are refused; more moving joints than
`eectl.limits.MAX_JOINTS` are refused before the chain is built.  Every number
read is a decimal in ASCII digits (XML Schema's ``double`` without INF and NaN,
as URDF readers parse it), with URDF's count (three for ``xyz`` and ``rpy``).
What URDF leaves out takes URDF's default (no ``<origin>``: the identity; no
``<axis>``: 1 0 0); what it requires (``<mass value>``, the six attributes of
``<inertia>``) is required; an element URDF gives once (``<origin>``,
``<inertial>``, ...) is refused twice, since readers differ on which one counts.
Elements eectl does not read (geometry, materials, extensions) are not looked at.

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
  must have z = 0.  A ``<limit>`` with both ``lower`` and ``upper`` gives ``range``
  (one of them alone is refused: URDF readers take the other as 0 or as no limit).
- URDF has no gravity: an optional element ``<eectl plane="vertical" gravity="9.81"/>``
  under ``<robot>`` (eectl's extension, ignored by other readers) gives ``plane``,
  ``gravity``, ``title`` and ``source``; without it the plane is horizontal.

Refused, with the element named: a file that is not well-formed XML or has a
DTD, a root other than ``<robot>``, floating or planar joints, mimic joints, a
branching tree or links not connected to the root, an axis or origin out of the
plane, a moving link without mass, geometry the format cannot express.
"""

from __future__ import annotations

import math
import re
import xml.etree.ElementTree as ElementTree
from dataclasses import dataclass
from xml.parsers import expat

import numpy
import sympy

from eectl.errors import RobotFileError
from eectl.limits import MAX_JOINTS

#: Largest |z|, |sin| of a tilt, or distance off a line (m) read as zero: URDF numbers are decimal text.
TOLERANCE = 1e-12
#: Deepest nesting of elements read: URDF's own nest five deep, extensions (``<gazebo>``) a few more.
MAX_DEPTH = 100
#: A number as URDF readers accept it: XML Schema's ``double`` in ASCII digits, without INF and NaN.
_NUMBER = re.compile(r"[+-]?([0-9]+(\.[0-9]*)?|\.[0-9]+)([eE][+-]?[0-9]+)?")
#: XML's white space, which alone separates the numbers of a list (not Python's wider ``str.split``).
_SPACE = " \t\r\n"
_SHOWN = 40  # characters of a value from the file quoted in a message
_EXTENSION = "eectl"
_EXTENSION_ATTRIBUTES = ("plane", "gravity", "title", "source")
_MOVING = ("revolute", "continuous", "prismatic")
_INERTIA = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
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


@dataclass(frozen=True, eq=False)
class _Inertial:
    """A link's ``<inertial>``: mass, origin (4x4) and inertia tensor (3x3) in that origin's frame."""

    mass: float
    origin: numpy.ndarray
    inertia: numpy.ndarray


@dataclass(frozen=True)
class _Link:
    name: str
    inertial: _Inertial | None


@dataclass(frozen=True, eq=False)
class _Joint:
    """A ``<joint>`` as read: ``origin`` a 4x4 transform, ``limit`` (lower, upper) or None."""

    name: str
    type: str
    parent: str
    child: str
    origin: numpy.ndarray
    axis: tuple[float, float, float]
    limit: tuple[float, float] | None
    mimic: bool


@dataclass(frozen=True)
class _Reader:
    """The URDF file being read: every refusal names the file and the element."""

    path: str

    def error(self, element: str, problem: str) -> RobotFileError:
        return RobotFileError(self.path, element, problem)

    def child(self, parent: ElementTree.Element, tag: str, where: str) -> ElementTree.Element | None:
        """The ``<tag>`` child of ``parent`` (``where``), None without one; two are refused."""
        found = parent.findall(tag)
        if len(found) > 1:
            raise self.error(f"{where} {tag}", f"{len(found)} <{tag}> elements: URDF gives at most one")
        return found[0] if found else None

    def values(self, element: ElementTree.Element, name: str, where: str, count: int, default=None) -> tuple:
        """The ``count`` numbers of attribute ``name`` of ``element`` (``where``); ``default`` if it is
        absent, refused then if ``default`` is None (URDF requires it)."""
        text = element.get(name)
        if text is None:
            if default is None:
                raise self.error(where, f"missing attribute '{name}'")
            return default
        stripped = text.strip(_SPACE)
        tokens = re.split(f"[{_SPACE}]+", stripped) if stripped else []
        if len(tokens) != count:
            raise self.error(f"{where} {name}", f"{_shown(text)} has {len(tokens)} numbers, URDF gives {count}")
        numbers = []
        for token in tokens:
            if not _NUMBER.fullmatch(token):
                raise self.error(
                    f"{where} {name}",
                    f"{_shown(token)} is not a decimal number (ASCII digits, with a sign, a point, an exponent)",
                )
            numbers.append(float(token))
            if not math.isfinite(numbers[-1]):
                raise self.error(f"{where} {name}", f"{_shown(token)} is beyond the range of a double")
        return tuple(numbers)

    def planar(self, matrix: numpy.ndarray, element: str) -> _Planar:
        """A 4x4 transform that must keep the plane z = 0: no z offset, a turn about z only."""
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
    reader = _Reader(path)
    root = _parse_xml(reader, raw)
    if root.tag != "robot":
        raise reader.error(f"<{_cut(root.tag)}>", "the root element of a URDF must be <robot>")
    name = root.get("name")
    if name is None:
        raise reader.error("robot", "missing attribute 'name'")
    moving = sum(joint.get("type") in _MOVING for joint in root.findall("joint"))
    if moving > MAX_JOINTS:  # before anything is built from a file of thousands of links
        raise reader.error(
            "robot", f"{moving} moving joints (revolute, continuous, prismatic): eectl analyses at most {MAX_JOINTS}"
        )
    links = [_read_link(reader, element) for element in root.findall("link")]
    chain = _chain(reader, links, [_read_joint(reader, element) for element in root.findall("joint")])
    table = {"name": name, **_extension(reader, root)}
    table.update(_joints(reader, links, chain))
    return table


def _parse_xml(reader: _Reader, raw: bytes) -> ElementTree.Element:
    """The element tree of ``raw``, parsed by expat, which reads the encoding the file declares.

    A DTD is refused where the parser meets its start, before any of its
    declarations is read; entity declarations and references to external
    entities, which only a DTD brings, are refused as well should one get there.
    """
    builder, parser, depth = ElementTree.TreeBuilder(), expat.ParserCreate(), 0

    def start(tag, attributes):
        nonlocal depth
        depth += 1
        if depth > MAX_DEPTH:
            raise reader.error("", f"elements nested deeper than {MAX_DEPTH} levels (line {parser.CurrentLineNumber})")
        builder.start(tag, attributes)

    def end(tag):
        nonlocal depth
        depth -= 1
        builder.end(tag)

    def declaration(*_):
        raise reader.error(
            "", f"a DTD or entity declaration (line {parser.CurrentLineNumber}): eectl reads URDF without them"
        )

    parser.StartElementHandler, parser.EndElementHandler = start, end
    parser.StartDoctypeDeclHandler = parser.EntityDeclHandler = declaration
    parser.UnparsedEntityDeclHandler = parser.ExternalEntityRefHandler = declaration
    try:
        parser.Parse(raw, True)
    except RobotFileError:
        raise
    except expat.ExpatError as exc:
        raise reader.error("", f"not well-formed XML ({exc})") from None
    except (LookupError, ValueError) as exc:  # from the Python codec of an encoding that expat does not know
        raise reader.error("", f"an encoding eectl cannot read ({_shown(str(exc))})") from None
    return builder.close()


def _read_link(reader: _Reader, element: ElementTree.Element) -> _Link:
    name = element.get("name")
    if not name:
        raise reader.error("link", "an element without a 'name' attribute")
    where = f"link {_shown(name)}"
    inertial = reader.child(element, "inertial", where)
    return _Link(name, None if inertial is None else _read_inertial(reader, inertial, f"{where} inertial"))


def _read_inertial(reader: _Reader, element: ElementTree.Element, where: str) -> _Inertial:
    """An ``<inertial>``: URDF requires its ``<mass value>`` and all six attributes of ``<inertia>``."""
    mass = reader.child(element, "mass", where)
    if mass is None:
        raise reader.error(where, 'no <mass value="..."/>')
    inertia = reader.child(element, "inertia", where)
    if inertia is None:
        raise reader.error(where, "no <inertia>")
    ixx, ixy, ixz, iyy, iyz, izz = (reader.values(inertia, name, f"{where} inertia", 1)[0] for name in _INERTIA)
    tensor = numpy.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    return _Inertial(reader.values(mass, "value", f"{where} mass", 1)[0], _read_origin(reader, element, where), tensor)


def _read_joint(reader: _Reader, element: ElementTree.Element) -> _Joint:
    name = element.get("name")
    if not name:
        raise reader.error("joint", "an element without a 'name' attribute")
    where = f"joint {_shown(name)}"
    if element.get("type") is None:
        raise reader.error(where, "missing attribute 'type'")
    links = []
    for role in ("parent", "child"):
        end = reader.child(element, role, where)
        if end is None or end.get("link") is None:
            raise reader.error(f"{where} {role}", f'missing <{role} link="..."/>')
        links.append(end.get("link"))
    axis = reader.child(element, "axis", where)
    return _Joint(
        name=name,
        type=element.get("type"),
        parent=links[0],
        child=links[1],
        origin=_read_origin(reader, element, where),
        axis=(1.0, 0.0, 0.0) if axis is None else reader.values(axis, "xyz", f"{where} axis", 3),
        limit=_read_limit(reader, reader.child(element, "limit", where), f"{where} limit"),
        mimic=reader.child(element, "mimic", where) is not None,
    )


def _read_origin(reader: _Reader, parent: ElementTree.Element, where: str) -> numpy.ndarray:
    """The 4x4 transform of the ``<origin>`` of ``parent``: roll about x, pitch about y, yaw about z
    (fixed axes), then ``xyz``; each defaults to 0 0 0, and no ``<origin>`` is the identity."""
    element = reader.child(parent, "origin", where)
    if element is None:
        return numpy.eye(4)
    x, y, z = reader.values(element, "xyz", f"{where} origin", 3, (0.0, 0.0, 0.0))
    roll, pitch, yaw = reader.values(element, "rpy", f"{where} origin", 3, (0.0, 0.0, 0.0))
    (cr, cp, cy), (sr, sp, sy) = numpy.cos([roll, pitch, yaw]), numpy.sin([roll, pitch, yaw])
    return numpy.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr, x],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr, y],
            [-sp, cp * sr, cp * cr, z],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )


def _read_limit(reader: _Reader, element: ElementTree.Element | None, where: str) -> tuple[float, float] | None:
    """(lower, upper) of a ``<limit>`` that gives both, else None; its ``effort`` and ``velocity`` checked."""
    if element is None:
        return None
    for name in ("effort", "velocity"):  # not used, but numbers as URDF requires
        if name in element.attrib:
            reader.values(element, name, where, 1)
    given = [name for name in ("lower", "upper") if name in element.attrib]
    if len(given) == 1:
        raise reader.error(
            where, f"'{given[0]}' without the other: give both, or neither (URDF readers take it as 0 or as no limit)"
        )
    if not given:
        return None
    return reader.values(element, "lower", where, 1)[0], reader.values(element, "upper", where, 1)[0]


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
                f"{_EXTENSION} attribute {_shown(name)}", f"unknown (known: {', '.join(_EXTENSION_ATTRIBUTES)})"
            )
    if "gravity" in attributes:
        (attributes["gravity"],) = reader.values(elements[0], "gravity", _EXTENSION, 1)
    return attributes


def _chain(reader: _Reader, links: list[_Link], joints: list[_Joint]) -> list[_Joint]:
    """The joints from the root link to the leaf, checked to form one serial chain."""
    names = {}
    for link in links:
        if link.name in names:
            raise reader.error(f"link {_shown(link.name)}", "defined twice")
        names[link.name] = link
    children, parent_joint, joint_names = {}, {}, set()
    for joint in joints:
        where = f"joint {_shown(joint.name)}"
        if joint.name in joint_names:
            raise reader.error(where, "defined twice")
        joint_names.add(joint.name)
        for role, link in (("parent", joint.parent), ("child", joint.child)):
            if link not in names:
                raise reader.error(f"{where} {role}", f"no link named {_shown(link)}")
        if joint.child in parent_joint:
            raise reader.error(
                where,
                f"link {_shown(joint.child)} is already the child of joint {_shown(parent_joint[joint.child].name)} "
                "(in a serial chain a link has one parent)",
            )
        parent_joint[joint.child] = joint
        children.setdefault(joint.parent, []).append(joint)
    roots = [name for name in names if name not in parent_joint]
    if len(roots) != 1:
        if not names:
            problem = "no <link> elements"
        elif not roots:
            problem = "no root link (the joints form a loop)"
        else:
            problem = f"{len(roots)} root links ({_listed(roots)}): a serial chain has one"
        raise reader.error("robot", problem)
    chain, link = [], roots[0]
    while link in children:
        if len(children[link]) > 1:
            branches = _listed([j.name for j in children[link]])
            raise reader.error(
                f"link {_shown(link)}", f"the tree branches here (joints {branches}): eectl reads serial chains"
            )
        chain.append(children[link][0])
        link = children[link][0].child
    if len(chain) != len(joints):
        on_chain = {j.name for j in chain}
        stray = next(j for j in joints if j.name not in on_chain)
        raise reader.error(f"joint {_shown(stray.name)}", f"not on the chain from the root link {_shown(roots[0])}")
    return chain


def _joints(reader: _Reader, links: list[_Link], chain: list[_Joint]) -> dict:
    """``base`` and ``joints`` of the table (see the module docstring for the mapping)."""
    links = {link.name: link for link in links}
    placement, moving = _Planar(), []  # placement: the current link's frame in the last moving link's frame
    bodies = [[]]  # per moving link (after the first entry, the links fixed to the world): (link, placement)
    for joint in chain:
        where = f"joint {_shown(joint.name)}"
        if joint.type not in (*_MOVING, "fixed"):
            raise reader.error(
                f"{where} type",
                f"{_shown(joint.type)} joints are not accepted "
                "(a planar serial chain has revolute, continuous, prismatic and fixed joints)",
            )
        if joint.mimic:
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
        where = f"joint {_shown(joint.name)}"
        after = moving[i + 1][1] if i + 1 < len(moving) else tip
        next_where = f"joint {_shown(moving[i + 1][0].name)} origin" if i + 1 < len(moving) else "the end effector"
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
        com = _on_line(reader, body.com, turn, f"link {_shown(joint.child)} inertial origin", joint)
        table = {
            "name": joint.name,
            "type": "prismatic" if joint.type == "prismatic" else "revolute",
            "axis": math.remainder(axis, math.tau),
            "link": {"mass": body.mass, "length": length, "com": com, "inertia": body.izz},
        }
        if joint.type != "continuous" and joint.limit is not None:
            table["range"] = list(joint.limit)
        tables.append(table)
    return {"base": [base.x, base.y], "joints": tables}


def _check_normal_axis(reader: _Reader, joint: _Joint, where: str) -> None:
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


def _in_plane_axis(reader: _Reader, joint: _Joint, where: str) -> float:
    """The sliding direction of a prismatic joint, as an angle in its joint frame."""
    axis = _unit_axis(reader, joint, where)
    if abs(axis[2]) > TOLERANCE:
        raise reader.error(
            f"{where} axis", f"{_vector(joint.axis)} is not in the plane: a prismatic joint slides in z = 0"
        )
    return math.atan2(axis[1], axis[0])


def _unit_axis(reader: _Reader, joint: _Joint, where: str):
    norm = math.hypot(*joint.axis)
    if not math.isfinite(norm) or norm == 0:
        raise reader.error(f"{where} axis", f"{_vector(joint.axis)} is not a direction (three numbers, not all 0)")
    return numpy.asarray(joint.axis) / norm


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


def _on_line(reader: _Reader, point: tuple[float, float], turn: float, element: str, joint: _Joint) -> float:
    """The distance of ``point`` (URDF link frame) along the robot-file link's x axis; refused off it."""
    c, s = math.cos(turn), math.sin(turn)
    along, across = c * point[0] + s * point[1], -s * point[0] + c * point[1]
    if abs(across) > TOLERANCE * max(1.0, abs(along)):
        line = (
            f"the x axis of link {_shown(joint.child)} (a prismatic joint keeps the previous link's orientation)"
            if joint.type == "prismatic"
            else f"the line of link {_shown(joint.child)} from joint {_shown(joint.name)} to the next joint"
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
        if inertial is None or inertial.mass == 0:
            continue
        where = f"link {_shown(link.name)} inertial"
        if inertial.mass < 0:
            raise reader.error(f"{where} mass", f"negative mass ({inertial.mass:g})")
        frame = inertial.origin
        if abs(frame[2, 3]) > TOLERANCE:
            raise reader.error(f"{where} origin", f"z = {frame[2, 3]:g}: the chain must lie in the plane z = 0")
        turned = frame[:3, :3] @ inertial.inertia @ frame[:3, :3].T
        com = placement.apply(float(frame[0, 3]), float(frame[1, 3]))
        pieces.append(_Body(inertial.mass, com, float(turned[2, 2])))
    if not pieces:
        raise reader.error(
            f"link {_shown(parts[0][0].name)}",
            f"no <inertial> with a positive <mass>: eectl needs the mass "
            f"of every link that moves (joint {_shown(joint_name)})",
        )
    if len(pieces) == 1:
        return pieces[0]
    mass = sum(p.mass for p in pieces)
    com = tuple(sum(p.mass * p.com[k] for p in pieces) / mass for k in range(2))
    izz = sum(p.izz + p.mass * ((p.com[0] - com[0]) ** 2 + (p.com[1] - com[1]) ** 2) for p in pieces)
    return _Body(mass, com, izz)


def _vector(values) -> str:
    return "(" + ", ".join(f"{float(v):g}" for v in values) + ")"


def _cut(text: str) -> str:
    return text if len(text) <= _SHOWN else text[:_SHOWN] + "..."


def _shown(text: str) -> str:
    """A name or value from the file, quoted for a one-line message: escaped, cut after a few words."""
    return repr(_cut(text))


def _listed(names: list[str], most: int = 5) -> str:
    more = f" and {len(names) - most} more" if len(names) > most else ""
    return ", ".join(_shown(name) for name in names[:most]) + more


# ------------------------------------------------------------------------------------------ writing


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
