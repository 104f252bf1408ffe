"""URDF in: a planar serial chain read from URDF (`eectl.model.urdf_export` writes one).

:func:`urdf_table` turns the bytes of a URDF file into the table a robot file
parses to, which :func:`eectl.model.robot.load_robot` then validates as it validates
TOML.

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
Elements eectl does not read (geometry, materials, Drake's ``<frame>``) are not
looked at.  XML namespaces are taken as URDF's readers take them: the elements in
the root's namespace are URDF's, matched by local name; elements of another
namespace (``<drake:...>``) and prefixed attributes (``xsi:schemaLocation``) are
extensions, not read.

Conventions (docs/robot-file.md, "URDF", says the same):

- The root link is the world; a joint whose parent is ``world``, with no
  ``<link name="world">``, hangs from that implicit root (as Drake reads it).
- The chain moves in a plane: every revolute (or continuous) axis is parallel to
  one direction d, every prismatic axis normal to it, at the zero configuration
  and so at every one; offsets along d do not matter.  The plane's coordinates are
  (e1, e2) of the right-handed frame (e1, e2, d): for a plane normal to the world's
  z, d = +z and (e1, e2) = (x, y) (a revolute axis -z is refused: the coordinate
  would turn clockwise); otherwise e2 is the world's +z projected onto the plane
  (up) and e1 = e2 x d, with d along the first revolute axis (the other revolute
  axes must point the same way), so that positive joint angles turn counterclockwise
  in (e1, e2).  Without revolute joints d is chosen so that e1 points along +x
  (+y for a plane normal to x).  Drake's acrobot, axes +y: e1 = -x, e2 = +z.
- Gravity is the world's -z, as in URDF: a plane normal to z is horizontal, any
  other is vertical with the share of gravity that lies in it (all of it when
  the plane contains z), along -e2.  An element ``<eectl plane="..." gravity="..."/>``
  under ``<robot>`` (eectl's extension, ignored by other readers) says otherwise:
  its ``plane`` and ``gravity`` are the robot file's (``vertical``: gravity along -e2).
  Its ``title`` and ``source`` are the robot file's too.
- Fixed joints are merged: links fixed to the root link do not move (their
  inertia is ignored, their offsets place the first joint); a link fixed to a
  moving link adds its inertia to it.  The end effector is the origin of the
  last link of the chain (e.g. a ``tool`` link on a trailing fixed joint).
- A link's frame may be turned against the URDF link frame (the turn goes into
  the revolute ``axis`` offsets), so a joint origin off the parent link's x axis
  is accepted where the format can express it: the next joint and the centre of
  mass of a link must lie on one line through its joint (for a link moved by a
  prismatic joint, on the line of the previous link's x axis, which it keeps).
  A URDF link frame's own direction in the plane is its x axis projected onto it.
- The moment of inertia about d through the centre of mass, d' R I R' d with R the
  inertial frame's orientation in the world, is ``link.inertia``.  A ``<limit>``
  with both ``lower`` and ``upper`` gives ``range`` (one of them alone is refused:
  URDF readers take the other as 0 or as no limit).
- Actuation (``[actuation] inputs``), in this order: ``<eectl inputs="..."/>``
  (``tip-force``, ``tip-wrench``, or joint names separated by spaces or commas);
  else the joints named by ``<transmission>`` elements (ROS's convention); else,
  where some moving joints have ``<limit effort="0">``, the other joints; else the
  tip force (also when every joint has effort 0, as a tip-force robot is written).
- ``<dynamics damping/friction>`` is not modelled: a `ModelNote` warning names
  the joints (the command line prints it as one ``eectl:`` line on stderr).

Refused, with the element named: a file that is not well-formed XML or has a
DTD, a root other than ``<robot>``, floating or planar joints, mimic joints, a
branching tree or links not connected to the root, axes that do not make a plane
as above, a moving link without mass, geometry the format cannot express, a
transmission or ``<eectl inputs>`` that names no moving joint.
"""

from __future__ import annotations

import itertools
import math
import re
import warnings
import xml.etree.ElementTree as ElementTree
from dataclasses import dataclass
from xml.parsers import expat

import numpy

from eectl.errors import ModelNote, RobotFileError
from eectl.limits import MAX_JOINTS

#: Largest |z|, |sin| of a tilt, or distance off a line (m) read as zero: URDF numbers are decimal text.
TOLERANCE = 1e-12
#: Deepest nesting of elements read: URDF's own nest five deep, extensions (``<gazebo>``) a few more.
MAX_DEPTH = 100
#: The magnitude of URDF's gravity (m/s², along the world's -z), of which a tilted plane gets its share.
GRAVITY = 9.81
#: A number as URDF readers accept it: XML Schema's ``double`` in ASCII digits, without INF and NaN.
_NUMBER = re.compile(r"[+-]?([0-9]+(\.[0-9]*)?|\.[0-9]+)([eE][+-]?[0-9]+)?")
#: XML's white space, which alone separates the numbers of a list (not Python's wider ``str.split``).
_SPACE = " \t\r\n"
_SHOWN = 40  # characters of a value from the file quoted in a message
#: eectl's own element under ``<robot>`` (other readers ignore it).
EXTENSION = "eectl"
EXTENSION_ATTRIBUTES = ("plane", "gravity", "title", "source", "inputs")
_TIP_INPUTS = ("tip-force", "tip-wrench")
_MOVING = ("revolute", "continuous", "prismatic")
_INERTIA = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
_LOSSES = ("damping", "friction")  # the attributes of <dynamics>
#: The implicit root link that Drake and Gazebo let a URDF name without declaring it.
WORLD = "world"
X, Y, Z = numpy.eye(3)  # the world's axes


@dataclass(frozen=True)
class _Planar:
    """A rigid motion of the plane: turn by ``angle``, then move by (x, y)."""

    x: float = 0.0
    y: float = 0.0
    angle: float = 0.0

    def local(self, point: tuple[float, float]) -> tuple[float, float]:
        """A point of the plane in this frame's coordinates."""
        c, s = math.cos(self.angle), math.sin(self.angle)
        dx, dy = point[0] - self.x, point[1] - self.y
        return c * dx + s * dy, -s * dx + c * dy


@dataclass(frozen=True, eq=False)
class _Plane:
    """The plane of motion: ``frame`` has the rows e1, e2, d (world directions, right-handed)."""

    frame: numpy.ndarray

    @property
    def normal(self) -> numpy.ndarray:
        return self.frame[2]

    @property
    def upright(self) -> float:
        """|d x z|: the share of the world's gravity that lies in the plane (0: horizontal, 1: vertical)."""
        share = float(numpy.linalg.norm(numpy.cross(self.normal, Z)))
        return 1.0 if share > 1 - TOLERANCE else 0.0 if share <= TOLERANCE else share

    def point(self, point: numpy.ndarray) -> tuple[float, float]:
        """A world point's coordinates (e1, e2) in the plane (its offset along d dropped)."""
        return float(self.frame[0] @ point), float(self.frame[1] @ point)

    def placement(self, transform: numpy.ndarray) -> _Planar:
        """A link frame (4x4, world) in the plane: its origin, and the direction of its x axis there
        (0, the direction of e1, for an x axis along d)."""
        x, y = self.point(transform[:3, 0])
        angle = math.atan2(y, x) if math.hypot(x, y) > 1e-6 else 0.0
        return _Planar(*self.point(transform[:3, 3]), angle)


@dataclass(frozen=True)
class _Body:
    """The mass, centre of mass (plane coordinates) and central moment about d of a rigid set of links."""

    mass: float
    com: tuple[float, float]
    inertia: float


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
    """A ``<joint>`` as read: ``origin`` a 4x4 transform, ``limit`` (lower, upper) or None, ``effort``
    its limit's or None, ``losses`` the attributes of its ``<dynamics>`` that are not 0."""

    name: str
    type: str
    parent: str
    child: str
    origin: numpy.ndarray
    axis: tuple[float, float, float]
    limit: tuple[float, float] | None
    effort: float | None
    losses: tuple[str, ...]
    mimic: bool

    @property
    def moving(self) -> bool:
        return self.type != "fixed"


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


def urdf_table(raw: bytes, path: str) -> dict:
    """The robot-file table of a URDF planar serial chain; RobotFileError naming the element otherwise.

    A chain with ``<dynamics>`` damping or friction, which the model leaves out, is
    read all the same, with a `ModelNote` warning that names its joints.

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
    extension = _extension(reader, root)
    chained, plane = _joints(reader, links, chain)
    table = {"name": name, **{k: v for k, v in extension.items() if k in ("title", "source")}}
    table.update(_gravity(extension, plane))
    table.update(chained)
    table.update(_actuation(reader, root, extension.get("inputs"), chain))
    damped = [joint for joint in chain if joint.moving and joint.losses]
    if damped:
        losses = " and ".join(name for name in _LOSSES if any(name in joint.losses for joint in damped))
        warnings.warn(
            f"{path}: the {losses} of joints {_listed([j.name for j in damped])} (<dynamics>) "
            "is not modelled: eectl's joints have no friction",
            ModelNote,
            stacklevel=2,
        )
    return table


def _parse_xml(reader: _Reader, raw: bytes) -> ElementTree.Element:
    """The element tree of ``raw``, parsed by expat, which reads the encoding the file declares.

    A DTD is refused where the parser meets its start, before any of its
    declarations is read; entity declarations and references to external
    entities, which only a DTD brings, are refused as well should one get there.
    Namespaces are resolved as URDF's readers ignore them: the elements in the
    root's namespace (none, or Drake's ``xmlns="https://drake.mit.edu"``) keep
    their local name, those of another namespace (or of an undeclared prefix) get a
    ``{namespace}`` name that no URDF element has; prefixed attributes are dropped.
    """
    builder, parser, depth = ElementTree.TreeBuilder(), expat.ParserCreate(), 0
    scopes = [({"": None}, None)]  # per open element: prefix -> namespace in scope, and its tree name
    urdf = []  # the root's namespace

    def start(tag, attributes):
        nonlocal depth
        depth += 1
        if depth > MAX_DEPTH:
            raise reader.error("", f"elements nested deeper than {MAX_DEPTH} levels (line {parser.CurrentLineNumber})")
        scope = scopes[-1][0]
        declared = {k.partition(":")[2]: v for k, v in attributes.items() if k == "xmlns" or k.startswith("xmlns:")}
        if declared:
            scope = {**scope, **declared}
        prefix, _, local = tag.rpartition(":")
        namespace = scope.get(prefix, f"undeclared prefix {prefix}")
        if not urdf:
            urdf.append(namespace)
        name = local if namespace == urdf[0] else f"{{{namespace}}}{local}"
        scopes.append((scope, name))
        builder.start(name, {k: v for k, v in attributes.items() if ":" not in k and k != "xmlns"})

    def end(tag):
        nonlocal depth
        depth -= 1
        builder.end(scopes.pop()[1])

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
    limit = reader.child(element, "limit", where)
    dynamics = reader.child(element, "dynamics", where)
    losses = () if dynamics is None else _losses(reader, dynamics, f"{where} dynamics")
    return _Joint(
        name=name,
        type=element.get("type"),
        parent=links[0],
        child=links[1],
        origin=_read_origin(reader, element, where),
        axis=(1.0, 0.0, 0.0) if axis is None else reader.values(axis, "xyz", f"{where} axis", 3),
        limit=_read_limit(reader, limit, f"{where} limit"),
        effort=None if limit is None else reader.values(limit, "effort", f"{where} limit", 1, (None,))[0],
        losses=losses,
        mimic=reader.child(element, "mimic", where) is not None,
    )


def _losses(reader: _Reader, element: ElementTree.Element, where: str) -> tuple[str, ...]:
    """The attributes of a ``<dynamics>`` (damping, friction) that are not 0."""
    return tuple(name for name in _LOSSES if reader.values(element, name, where, 1, (0.0,))[0] != 0)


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
    for name in ("effort", "velocity"):  # numbers as URDF requires (effort says which joints are free)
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
    """``plane``, ``gravity``, ``title``, ``source`` and ``inputs`` from the optional ``<eectl>`` element."""
    elements = root.findall(EXTENSION)
    if len(elements) > 1:
        raise reader.error(EXTENSION, f"{len(elements)} <{EXTENSION}> elements: give at most one")
    if not elements:
        return {}
    attributes = dict(elements[0].attrib)
    for name in attributes:
        if name not in EXTENSION_ATTRIBUTES:
            raise reader.error(
                f"{EXTENSION} attribute {_shown(name)}", f"unknown (known: {', '.join(EXTENSION_ATTRIBUTES)})"
            )
    if "gravity" in attributes:
        (attributes["gravity"],) = reader.values(elements[0], "gravity", EXTENSION, 1)
    return attributes


def _gravity(extension: dict, plane: _Plane) -> dict:
    """``plane`` and ``gravity`` of the table: the ``<eectl>`` element's, else the world's -z in the plane."""
    if "plane" in extension or not plane.upright:
        return {k: extension[k] for k in ("plane", "gravity") if k in extension}
    gravity = extension.get("gravity", GRAVITY) * plane.upright
    return {"plane": "vertical", **({"gravity": gravity} if "gravity" in extension or plane.upright < 1 else {})}


def _chain(reader: _Reader, links: list[_Link], joints: list[_Joint]) -> list[_Joint]:
    """The joints from the root link to the leaf, checked to form one serial chain."""
    names = {}
    for link in links:
        if link.name in names:
            raise reader.error(f"link {_shown(link.name)}", "defined twice")
        names[link.name] = link
    if WORLD not in names and any(joint.parent == WORLD for joint in joints):
        names[WORLD] = _Link(WORLD, None)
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


def _joints(reader: _Reader, links: list[_Link], chain: list[_Joint]) -> tuple[dict, _Plane]:
    """``base`` and ``joints`` of the table (see the module docstring for the mapping), and the plane."""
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
    moving = [joint for joint in chain if joint.moving]
    if not moving:
        raise reader.error("robot", "no revolute, continuous or prismatic joint")
    links = {link.name: link for link in links}
    frames = {chain[0].parent: numpy.eye(4)}  # every link's frame in the world at q = 0 (a child's is its joint's)
    bodies = {}  # per moving joint, the links it moves rigidly
    for joint in chain:
        frames[joint.child] = frames[joint.parent] @ joint.origin
        if joint.moving:
            owner = joint.name
            bodies[owner] = [links[joint.child]]
        elif bodies:  # links fixed to the root do not move
            bodies[owner].append(links[joint.child])
    axes = [frames[joint.child][:3, :3] @ _unit_axis(reader, joint) for joint in moving]
    plane = _plane(reader, moving, axes)
    tip = plane.point(frames[chain[-1].child][:3, 3])
    tables, theta = [], 0.0  # theta: the direction of the previous robot-file link (e1 before the first)
    for i, (joint, axis) in enumerate(zip(moving, axes)):
        frame = plane.placement(frames[joint.child])
        after = plane.placement(frames[moving[i + 1].child]) if i + 1 < len(moving) else None
        after = tip if after is None else (after.x, after.y)
        next_where = f"joint {_shown(moving[i + 1].name)} origin" if i + 1 < len(moving) else "the end effector"
        body = _body(reader, bodies[joint.name], frames, plane, joint.name)
        if joint.type == "prismatic":  # the link keeps the previous link's direction
            offset = math.atan2(plane.frame[1] @ axis, plane.frame[0] @ axis) - theta
        else:
            turned = frame.angle + _link_turn(frame.local(after), frame.local(body.com))
            offset, theta = turned - theta, turned
        origin, com_where = (frame.x, frame.y), f"link {_shown(joint.child)} inertial origin"
        length = _on_line(reader, origin, after, theta, next_where, joint)
        com = _on_line(reader, origin, body.com, theta, com_where, joint)
        table = {
            "name": joint.name,
            "type": "prismatic" if joint.type == "prismatic" else "revolute",
            "axis": math.remainder(offset, math.tau),
            "link": {"mass": body.mass, "length": length, "com": com, "inertia": body.inertia},
        }
        if joint.type != "continuous" and joint.limit is not None:
            table["range"] = list(joint.limit)
        tables.append(table)
    base = plane.placement(frames[moving[0].child])
    return {"base": [base.x, base.y], "joints": tables}, plane


def _plane(reader: _Reader, moving: list[_Joint], axes: list[numpy.ndarray]) -> _Plane:
    """The plane of motion of joints whose world axes are ``axes`` (see the module docstring).

    The normal d is, among the directions the axes suggest (z first, then each
    revolute axis, the normal of two prismatic axes, the vertical plane of one),
    the first that the fewest joints disagree with; the first of those is refused.
    """
    revolute = [a for joint, a in zip(moving, axes) if joint.type != "prismatic"]
    sliding = [a for joint, a in zip(moving, axes) if joint.type == "prismatic"]
    suggested = [Z, *revolute]
    suggested += [numpy.cross(a, b) for a, b in itertools.combinations(sliding, 2)]
    suggested += [numpy.cross(a, Z) if numpy.linalg.norm(numpy.cross(a, Z)) > TOLERANCE else Y for a in sliding]
    suggested = [d / numpy.linalg.norm(d) for d in suggested if numpy.linalg.norm(d) > TOLERANCE]

    def misfits(d):
        return [
            (joint, a)
            for joint, a in zip(moving, axes)
            if (abs(a @ d) if joint.type == "prismatic" else numpy.linalg.norm(numpy.cross(a, d))) > TOLERANCE
        ]

    normal = min(suggested, key=lambda d: len(misfits(d)))
    for joint, a in misfits(normal)[:1]:
        where, shown = f"joint {_shown(joint.name)} axis", _vector(joint.axis) + _in_world(joint, a)
        if joint.type == "prismatic":
            raise reader.error(where, f"{shown} is not normal to {_vector(normal)}, the axis of the plane of motion")
        raise reader.error(where, f"{shown} is not parallel to {_vector(normal)}, the axis of the plane of motion")
    horizontal = numpy.linalg.norm(numpy.cross(normal, Z)) <= TOLERANCE
    if horizontal:
        frame = numpy.array([X, Y, Z])
    else:
        if revolute and revolute[0] @ normal < 0:
            normal = -normal
        up = Z - (Z @ normal) * normal
        up /= numpy.linalg.norm(up)
        e1 = numpy.cross(up, normal)
        if not revolute and (e1[0] < -TOLERANCE or (abs(e1[0]) <= TOLERANCE and e1[1] < 0)):
            normal, e1 = -normal, -e1
        frame = numpy.array([e1, up, normal])
    first = next((joint for joint in moving if joint.type != "prismatic"), None)
    for joint, a in zip(moving, axes):
        if joint.type != "prismatic" and a @ frame[2] < 0:
            where, shown = f"joint {_shown(joint.name)} axis", _vector(joint.axis) + _in_world(joint, a)
            if horizontal:  # joint angles turn about +z
                raise reader.error(
                    where,
                    f"{shown} turns clockwise: eectl's joint angles turn about +z; "
                    "use axis 0 0 1 and negate the coordinate and its limits",
                )
            raise reader.error(
                where,
                f"{shown} turns against joint {_shown(first.name)}'s: eectl's joint angles all turn "
                "the same way; reverse the axis and negate the coordinate and its limits",
            )
    return _Plane(frame)


def _in_world(joint: _Joint, axis: numpy.ndarray) -> str:
    """`` (in the world (...))`` where a joint's axis, turned by the frames before it, is not as written."""
    written = numpy.asarray(joint.axis) / numpy.linalg.norm(joint.axis)
    return "" if numpy.allclose(written, axis, rtol=0, atol=TOLERANCE) else f" (in the world {_vector(axis)})"


def _unit_axis(reader: _Reader, joint: _Joint) -> numpy.ndarray:
    norm = math.hypot(*joint.axis)
    if not math.isfinite(norm) or norm == 0:
        raise reader.error(
            f"joint {_shown(joint.name)} axis", f"{_vector(joint.axis)} is not a direction (three numbers, not all 0)"
        )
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


def _on_line(reader: _Reader, origin, point, theta: float, element: str, joint: _Joint) -> float:
    """The distance of ``point`` from ``origin`` along the direction ``theta`` (plane coordinates);
    refused off that line."""
    c, s, dx, dy = math.cos(theta), math.sin(theta), point[0] - origin[0], point[1] - origin[1]
    along, across = c * dx + s * dy, -s * dx + c * dy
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


def _body(reader: _Reader, parts: list[_Link], frames: dict, plane: _Plane, joint_name: str) -> _Body:
    """The links moved rigidly by one joint, as one body: mass, centre of mass in the plane, moment about d."""
    pieces = []
    for link in parts:
        inertial = link.inertial
        if inertial is None or inertial.mass == 0:
            continue
        if inertial.mass < 0:
            raise reader.error(f"link {_shown(link.name)} inertial mass", f"negative mass ({inertial.mass:g})")
        frame = frames[link.name] @ inertial.origin
        d = frame[:3, :3].T @ plane.normal  # the normal in the inertia tensor's frame
        pieces.append(_Body(inertial.mass, plane.point(frame[:3, 3]), float(d @ inertial.inertia @ d)))
    if not pieces:
        raise reader.error(
            f"link {_shown(parts[0].name)}",
            f"no <inertial> with a positive <mass>: eectl needs the mass "
            f"of every link that moves (joint {_shown(joint_name)})",
        )
    if len(pieces) == 1:
        return pieces[0]
    mass = sum(p.mass for p in pieces)
    com = tuple(sum(p.mass * p.com[k] for p in pieces) / mass for k in range(2))
    inertia = sum(p.inertia + p.mass * ((p.com[0] - com[0]) ** 2 + (p.com[1] - com[1]) ** 2) for p in pieces)
    return _Body(mass, com, inertia)


def _actuation(reader: _Reader, root: ElementTree.Element, inputs: str | None, chain: list[_Joint]) -> dict:
    """``actuation`` of the table: ``<eectl inputs>``, else the ``<transmission>`` joints, else the
    joints without ``effort="0"`` where some have it; {} (the tip force) otherwise."""
    transmitted = _transmissions(reader, root, chain)
    moving = [joint.name for joint in chain if joint.moving]
    if inputs is not None:
        where = f"{EXTENSION} inputs"
        if inputs.strip(_SPACE) in _TIP_INPUTS:
            return {"actuation": {"inputs": inputs.strip(_SPACE)}}
        names = [name for name in re.split(f"[{_SPACE},]+", inputs) if name]
        if not names:
            raise reader.error(where, f"expected {' or '.join(_TIP_INPUTS)} or joint names, got {_shown(inputs)}")
        for name in names:
            _actuated(reader, name, where, chain)
            if names.count(name) > 1:
                raise reader.error(where, f"joint {_shown(name)} is named twice")
        actuated = set(names)
    elif transmitted:
        where, actuated = "transmission", transmitted
    else:
        free = {joint.name for joint in chain if joint.moving and joint.effort == 0}
        if not free or len(free) == len(moving):
            return {}
        where, actuated = 'limit effort="0"', set(moving) - free
    if len(actuated) >= len(moving):
        raise reader.error(
            where,
            f"every moving joint is actuated (m = n = {len(moving)}): eectl analyses robots with fewer "
            "inputs than joints, and a fully actuated chain has no passive joint",
        )
    return {"actuation": {"inputs": [name for name in moving if name in actuated]}}


def _transmissions(reader: _Reader, root: ElementTree.Element, chain: list[_Joint]) -> set[str]:
    """The joints that ``<transmission>`` elements name (``<joint name="..."/>``), each a moving joint."""
    named = set()
    for element in root.findall("transmission"):
        where = f"transmission {_shown(element.get('name', ''))}"
        joints = element.findall("joint")
        if not joints:
            raise reader.error(where, 'no <joint name="..."/>: a transmission drives a joint')
        for joint in joints:
            if joint.get("name") is None:
                raise reader.error(f"{where} joint", "missing attribute 'name'")
            named.add(_actuated(reader, joint.get("name"), f"{where} joint", chain))
    return named


def _actuated(reader: _Reader, name: str, where: str, chain: list[_Joint]) -> str:
    """``name``, checked to name a moving joint of the chain."""
    joint = next((joint for joint in chain if joint.name == name), None)
    if joint is None:
        moving = [joint.name for joint in chain if joint.moving]
        raise reader.error(where, f"no joint named {_shown(name)} (moving joints: {_listed(moving)})")
    if not joint.moving:
        raise reader.error(where, f"joint {_shown(name)} is fixed: it has no coordinate to drive")
    return name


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
