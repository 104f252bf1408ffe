"""Robot files: TOML -> a validated, immutable robot description.

The format is ``../shared/spec/robot-format.md`` (documented in the README).
Every number is kept exact (a sympy Rational, or a multiple of pi) so that the
symbolic derivation downstream gives exact results.

:func:`load_robot` refuses a bad file with one :class:`RobotFileError` that
names the file and the key, spelled as a path into the file: ``name``,
``parameters.l``, ``joints[2].link.mass``, ``explicit.inertia[1][2]``,
``steer.goal[3]``.  Indices are 1-based, as joints and matrix entries are
counted in the paper.

Two small extensions over the spec: ``[explicit]`` accepts ``ranges``, a list
of n ``[lo, hi]`` pairs (default ``[-pi, pi]`` each) playing the role of the
joints' ``range``; and wherever the spec asks for a number (ranges, ``[steer]``
values) an expression string in the parameters is accepted too.
"""

from __future__ import annotations

import hashlib
import json
import math
import re
import tomllib
from dataclasses import dataclass, field, fields, replace

import numpy
import sympy

from eectl.defaults import TIP_FORCE
from eectl.errors import ExpressionError, OptionError, RobotFileError
from eectl.limits import MAX_JOINTS
from eectl.model.expressions import check_arguments, check_name, exact_number, parse_expression
from eectl.model.inertia import inertia_configurations, inertia_problem
from eectl.model.numeric import lambdify
from eectl.model.urdf import urdf_table
from eectl.store.files import read_robot_bytes


@dataclass(frozen=True)
class Link:
    """Inertial and geometric data of one link of a planar chain (SI units)."""

    mass: sympy.Expr
    length: sympy.Expr
    com: sympy.Expr
    inertia: sympy.Expr


@dataclass(frozen=True)
class Joint:
    """One joint of a planar serial chain; joint i moves link i."""

    name: str
    type: str  # "prismatic" or "revolute"
    axis: sympy.Expr
    range: tuple[float, float]
    link: Link


@dataclass(frozen=True)
class ExplicitModel:
    """A model entered as B(q), U(q) and p(q) (the ``[explicit]`` table)."""

    coordinates: tuple[str, ...]
    inertia: sympy.ImmutableMatrix  # n x n, symmetric
    potential: sympy.Expr
    task: tuple[sympy.Expr, ...]  # m task coordinates p(q): J = dp/dq
    ranges: tuple[tuple[float, float], ...]
    input_names: tuple[str, ...]  # the inputs' names, F1..Fm unless the file names them


@dataclass(frozen=True)
class Actuation:
    """What the inputs u of B q'' + c + e = J^T u push (the ``[actuation]`` table of a chain).

    ``kind`` is ``"tip-force"`` (the paper's F = (Fx, Fy) at the tip), ``"tip-wrench"`` (Fx, Fy and
    a moment Mz about the normal to the plane) or ``"joints"`` (a generalized force on each of
    ``joints``, in the file's order: J has the rows of the identity).
    """

    kind: str = "tip-force"
    joints: tuple[str, ...] = ()

    @property
    def inputs(self) -> tuple[str, ...]:
        """The inputs' names: analysis.json's ``inputs`` and trajectory.csv's input columns."""
        if self.kind == "joints":
            return tuple(f"tau_{name}" for name in self.joints)
        return (*TIP_FORCE, "Mz") if self.kind == "tip-wrench" else TIP_FORCE


@dataclass(frozen=True)
class SteerDefaults:
    """The optional ``[steer]`` table; None where the file gives no value."""

    start: tuple[float, ...] | None = None
    start_velocity: tuple[float, ...] | None = None
    goal: tuple[float, ...] | None = None
    passive: tuple[str, ...] | None = None
    cycle_time: float | None = None
    max_accel: tuple[float, ...] | None = None
    phase1_gain: tuple[float, ...] | None = None


@dataclass(frozen=True)
class Robot:
    """A validated robot file.

    Expressions hold parameters as sympy Symbols (named as in ``[parameters]``)
    and joint coordinates as real Symbols named as in the file;
    ``parameters`` maps each parameter name to its exact value.
    Exactly one of ``joints`` and ``explicit`` is set.
    """

    name: str
    title: str
    source: str
    path: str
    content_hash: str  # sha256 hex digest of the file's bytes
    plane: str  # "horizontal" or "vertical"
    gravity: sympy.Expr
    base: tuple[sympy.Expr, sympy.Expr]
    parameters: tuple[tuple[str, sympy.Expr], ...]
    joints: tuple[Joint, ...] | None
    explicit: ExplicitModel | None
    steer: SteerDefaults
    actuation: Actuation = Actuation()  # chains only; an explicit model's inputs are its task's

    @property
    def coordinates(self) -> tuple[str, ...]:
        if self.joints is not None:
            return tuple(j.name for j in self.joints)
        return self.explicit.coordinates

    @property
    def n(self) -> int:
        return len(self.coordinates)

    @property
    def inputs(self) -> tuple[str, ...]:
        """The names of the m inputs u of B q'' + c + e = J^T u."""
        return self.actuation.inputs if self.joints is not None else self.explicit.input_names

    @property
    def m(self) -> int:
        return len(self.inputs)

    @property
    def ranges(self) -> tuple[tuple[float, float], ...]:
        if self.joints is not None:
            return tuple(j.range for j in self.joints)
        return self.explicit.ranges

    def passive_indices(self, names) -> tuple[int, ...]:
        """Indices of the passive coordinates named by the passive option (or [steer].passive), sorted."""
        if len(names) != self.n - self.m or len(set(names)) != len(names) or not set(names) <= set(self.coordinates):
            raise OptionError(
                "passive",
                f"expected {self.n - self.m} distinct names among {', '.join(self.coordinates)}, "
                f"got {', '.join(names)}",
            )
        return tuple(sorted(self.coordinates.index(p) for p in names))

    @property
    def parameter_values(self) -> dict[sympy.Symbol, sympy.Expr]:
        """Substitution that replaces every parameter symbol by its value."""
        return {sympy.Symbol(k, real=True): v for k, v in self.parameters}


def coordinate_symbol(name: str) -> sympy.Symbol:
    """The sympy symbol of a joint coordinate (real)."""
    return sympy.Symbol(name, real=True)


def velocity_symbol(name: str) -> sympy.Symbol:
    """The symbol of a joint velocity: the coordinate's name prefixed by ``d``."""
    return sympy.Symbol("d" + name, real=True)


_TOP_KEYS = (
    "name",
    "title",
    "source",
    "plane",
    "gravity",
    "base",
    "parameters",
    "joints",
    "explicit",
    "actuation",
    "steer",
)
_JOINT_KEYS = ("name", "type", "axis", "range", "link")
_LINK_KEYS = ("mass", "length", "com", "inertia")
_EXPLICIT_KEYS = ("coordinates", "inertia", "potential", "task", "ranges", "input_names")
_ACTUATION_KEYS = ("inputs",)
_TIP_INPUTS = ("tip-force", "tip-wrench")
_STEER_KEYS = tuple(f.name for f in fields(SteerDefaults))
_JOINT_TYPES = ("prismatic", "revolute")
_PLANES = ("horizontal", "vertical")
_FOLDER_NAME = re.compile(r"[A-Za-z0-9_-]+")
_DEFAULT_GRAVITY = 9.81
_NOT_FINITE = (sympy.zoo, sympy.oo, -sympy.oo, sympy.nan)
#: Bounds on the values of a file (SI units): every number, a range's ends, and
#: the link data (masses in [MIN_MASS, MAX_MASS] kg; inertias, lengths, centres of
#: mass, the base and gravity at most MAX_MAGNITUDE).  Outside them double
#: precision says nothing useful about a robot.
MAX_MAGNITUDE = 1e6
MAX_RANGE = 1e3
MIN_MASS, MAX_MASS = 1e-6, 1e6


def load_robot(path) -> Robot:
    """Read and validate a robot file; raise RobotFileError naming the key.

    Parameters
    ----------
    path : str or os.PathLike
        A TOML file in the format of ``robot-format.md``, or a ``.urdf`` file
        (see `eectl.model.urdf`), read as the table it maps to.

    Returns
    -------
    Robot
        Parameters appear in expressions as real Symbols named as in
        ``[parameters]``; their exact values are in ``Robot.parameters``.

    Raises
    ------
    RobotFileError
        If the file cannot be read, is not TOML, or breaks the format; the
        message names the file, the key and the problem, on one line.
    """
    file = _File(str(path))
    raw = file.read()
    data = file.parse(raw)
    file.check_keys(data, "", _TOP_KEYS)
    name = _robot_name(file, data)
    coordinates = _coordinate_names(file, data)
    parameters = _parameters(file, data, coordinates)
    file = replace(
        file,
        symbols={k: sympy.Symbol(k, real=True) for k, _ in parameters},
        values={sympy.Symbol(k, real=True): v for k, v in parameters},
    )
    plane = file.choice(data.get("plane", "horizontal"), "plane", _PLANES)
    gravity = file.expression(data.get("gravity", _DEFAULT_GRAVITY), "gravity")
    if file.real(gravity, "gravity", limit=1e3) <= 0:
        raise file.error("gravity", "must be positive")
    base = tuple(
        file.expression(x, f"base[{i}]") for i, x in _enumerate(file.array(data.get("base", [0, 0]), "base", 2))
    )
    actuation = Actuation()
    if "joints" in data:
        joints, explicit = _joints(file, data["joints"]), None
        actuation = _actuation(file, data.get("actuation", {}), joints)
        m, redundancy_key = len(actuation.inputs), "actuation.inputs" if "actuation" in data else "joints"
    elif "actuation" in data:
        raise file.error(
            "actuation", "only a [[joints]] chain has [actuation]: an explicit model's inputs are its task's"
        )
    else:
        joints, explicit = None, _explicit(file, data["explicit"], coordinates)
        m, redundancy_key = len(explicit.task), "explicit.task"
    n = len(coordinates)
    if n <= m:
        raise file.error(
            redundancy_key,
            f"the robot is not redundant: n = {n} joints for m = {m} inputs (need n > m)",
        )
    return Robot(
        name=name,
        title=file.string(data.get("title", name), "title"),
        source=file.string(data.get("source", ""), "source"),
        path=file.path,
        content_hash=hashlib.sha256(raw).hexdigest(),
        plane=plane,
        gravity=gravity,
        base=base,
        parameters=parameters,
        joints=joints,
        explicit=explicit,
        steer=_steer(file, data.get("steer", {}), coordinates, m),
        actuation=actuation,
    )


def read_toml(path) -> dict:
    """The TOML table of a robot file, read as `load_robot` reads it (regular file, size, UTF-8,
    byte order mark, nesting; a ``.urdf`` file mapped by `eectl.model.urdf`); RobotFileError otherwise.
    Nothing is validated beyond TOML."""
    file = _File(str(path))
    return file.parse(file.read())


#: Names of trajectory.csv's other columns: t, the inputs u1..um of (8) and the inputs' names.
_RESERVED = re.compile(r"u[1-9][0-9]*|t|Fx|Fy|Mz|F[1-9][0-9]*|tau_.*")


@dataclass(frozen=True)
class _File:
    """The file being read, and the parameters known so far.

    Every check goes through here so that every refusal names the file.
    """

    path: str
    symbols: dict[str, sympy.Symbol] = field(default_factory=dict)
    values: dict[sympy.Symbol, sympy.Expr] = field(default_factory=dict)

    def error(self, key: str, problem: str) -> RobotFileError:
        return RobotFileError(self.path, key, problem)

    def read(self) -> bytes:
        return read_robot_bytes(self.path)

    def parse(self, raw: bytes) -> dict:
        if self.path.lower().endswith(".urdf"):  # a planar chain in URDF, mapped to the same table
            return urdf_table(raw, self.path)
        raw = raw.removeprefix(b"\xef\xbb\xbf")  # a UTF-8 byte order mark, as some editors write
        if not raw.strip():
            raise self.error("", "the file is empty (a robot file needs at least 'name')")
        try:
            text = raw.decode("utf-8")
        except UnicodeDecodeError as exc:
            raise self.error("", f"not a UTF-8 text file (byte {exc.start + 1})") from None
        try:
            return tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            first_line = str(exc).splitlines()[0] if str(exc) else "syntax error"
            raise self.error("", f"not valid TOML: {first_line}") from None
        except RecursionError:
            raise self.error("", "not valid TOML for eectl: arrays or tables nested too deeply") from None

    def table(self, value, key: str) -> dict:
        if not isinstance(value, dict):
            raise self.error(key, f"expected a table, got {_kind(value)}")
        return value

    def check_keys(self, table: dict, key: str, known: tuple[str, ...]) -> None:
        for k in table:
            if k not in known:
                shown = k if re.fullmatch(r"[A-Za-z0-9_-]+", k) else json.dumps(k)  # a quoted TOML key, escaped
                where = f"{key}.{shown}" if key else shown
                raise self.error(where, f"unknown key (known: {', '.join(known)})")

    def required(self, table: dict, key: str, name: str):
        if name not in table:
            raise self.error(f"{key}.{name}" if key else name, "missing required key")
        return table[name]

    def string(self, value, key: str) -> str:
        """A string of one line without control characters: every string of a file reaches a terminal."""
        if not isinstance(value, str):
            raise self.error(key, f"expected a string, got {_kind(value)}")
        hidden = _CONTROL.search(value)
        if hidden:
            raise self.error(key, f"a control character (U+{ord(hidden.group()):04X}): use one line of text")
        return value

    def choice(self, value, key: str, allowed: tuple[str, ...]) -> str:
        if self.string(value, key) not in allowed:
            raise self.error(key, f"{value!r} is not one of: {', '.join(allowed)}")
        return value

    def array(self, value, key: str, length: int | None = None) -> list:
        if not isinstance(value, list):
            raise self.error(key, f"expected an array, got {_kind(value)}")
        if length is not None and len(value) != length:
            raise self.error(key, f"expected {length} entries, got {len(value)}")
        return value

    def identifier(self, value, key: str) -> str:
        """A name that expressions can refer to (a coordinate or a parameter).

        u1, u2, ... name the inputs of (8), and t, Fx, Fy, Mz, F1.., tau_... columns of
        trajectory.csv: they are reserved.
        """
        try:
            check_name(self.string(value, key))
        except ExpressionError as exc:
            raise self.error(key, str(exc)) from None
        if _RESERVED.fullmatch(value):
            raise self.error(key, f"{value!r} is reserved (a column of trajectory.csv: t, u1..um of (8) or an input)")
        return value

    def expression(self, value, key: str, names=None) -> sympy.Expr:
        """A TOML number or expression string, exact; names default to the parameters."""
        if isinstance(value, str):
            try:
                return parse_expression(value, self.symbols if names is None else names)
            except ExpressionError as exc:
                raise self.error(key, f"invalid expression {_shorten(value)}: {exc}") from None
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            try:
                return exact_number(value)
            except ExpressionError as exc:
                raise self.error(key, str(exc)) from None
        raise self.error(key, f"expected a number or an expression string, got {_kind(value)}")

    def real(self, expr: sympy.Expr, key: str, limit: float = MAX_MAGNITUDE) -> float:
        """The value of an expression in the parameters, as a finite float with |value| <= limit.

        Evaluated to 30 digits by sympy; a part whose value sympy cannot tell
        from zero at that precision (``sin(pi/7)**2 + cos(pi/7)**2 - 1``, an
        exact zero, comes out as "-0.e-166") is zero.
        """
        value = self.with_values(expr, key)
        try:
            number = complex(_chop(sympy.N(value, 30)))
        except (TypeError, ValueError, ZeroDivisionError):
            raise self.error(key, f"{_shorten(str(expr))} is not a number") from None
        except OverflowError:
            raise self.error(key, f"{_shorten(str(expr))} is not a finite number") from None
        if not (math.isfinite(number.real) and math.isfinite(number.imag)):
            raise self.error(key, f"{_shorten(str(expr))} is not a finite number")
        if number.imag != 0:
            raise self.error(key, f"{_shorten(str(expr))} is not a real number")
        if abs(number.real) > limit:
            raise self.error(key, f"{number.real:.3g} is out of range (|value| at most {limit:g})")
        return number.real

    def with_values(self, expr: sympy.Expr, key: str) -> sympy.Expr:
        """``expr`` with the parameters replaced by their values, refused where that makes it
        infinite (``1/a`` with a = 0) or applies a function to a number too large to evaluate."""
        value = expr.xreplace(self.values)
        if value.has(*_NOT_FINITE):
            raise self.error(
                key, f"{_shorten(str(expr))} is not finite with the parameter values (a division by zero?)"
            )
        try:
            check_arguments(value)
        except ExpressionError as exc:
            raise self.error(key, str(exc)) from None
        return value

    def number(self, value, key: str, limit: float = MAX_MAGNITUDE) -> float:
        return self.real(self.expression(value, key), key, limit)

    def numbers(self, value, key: str, length: int, what: str) -> tuple[float, ...]:
        if not isinstance(value, list) or len(value) != length:
            got = f"{len(value)} entries" if isinstance(value, list) else _kind(value)
            raise self.error(key, f"expected a list of {length} numbers ({what}), got {got}")
        return tuple(self.number(x, f"{key}[{i}]") for i, x in _enumerate(value))

    def range(self, value, key: str) -> tuple[float, float]:
        lo, hi = (self.number(x, f"{key}[{i}]", MAX_RANGE) for i, x in _enumerate(self.array(value, key, 2)))
        if not lo < hi:
            raise self.error(key, f"empty range: lo = {lo:g} is not below hi = {hi:g}")
        return lo, hi


def _chop(number: sympy.Expr) -> sympy.Expr:
    """Floats that sympy could not resolve (precision under 10 bits: it cannot tell them from 0) made 0."""
    return number.xreplace({f: sympy.Integer(0) for f in number.atoms(sympy.Float) if f._prec < 10})


def _enumerate(items):
    """Enumerate from 1, as keys count entries."""
    return enumerate(items, start=1)


def _kind(value) -> str:
    """How a TOML value's type is named in messages."""
    if isinstance(value, bool):
        return "a boolean"
    if isinstance(value, (int, float)):
        return "a number"
    if isinstance(value, str):
        return "a string"
    if isinstance(value, list):
        return "an array"
    if isinstance(value, dict):
        return "a table"
    return "a date/time"


#: What a string of a robot file may not hold: C0 and C1 controls, DEL (line breaks, escape sequences
#: that retitle or recolour a terminal) and the bidirectional overrides (text shown in another order).
_CONTROL = re.compile("[\x00-\x1f\x7f-\x9f\u061c\u200e\u200f\u202a-\u202e\u2066-\u2069]")


def _shorten(text: str, limit: int = 40) -> str:
    """``repr`` of a text, cut to `limit` characters, for one-line messages."""
    return repr(text if len(text) <= limit else text[:limit] + "...")


def _robot_name(file: _File, data: dict) -> str:
    name = file.string(file.required(data, "", "name"), "name")
    if not _FOLDER_NAME.fullmatch(name):
        raise file.error("name", f"{_shorten(name)} is not a folder name: use letters, digits, '_' and '-'")
    return name


def _coordinate_names(file: _File, data: dict) -> tuple[str, ...]:
    """The joint coordinates, from ``[[joints]]`` or ``[explicit]``, checked."""
    if "joints" in data and "explicit" in data:
        raise file.error("explicit", "give either [[joints]] or [explicit], not both")
    if "joints" in data:
        joints = data["joints"]
        if not isinstance(joints, list):
            raise file.error("joints", f"expected an array of tables [[joints]], got {_kind(joints)}")
        if not joints:
            raise file.error("joints", "expected at least one joint")
        if len(joints) > MAX_JOINTS:
            raise file.error("joints", f"{len(joints)} joints: eectl analyses chains of at most {MAX_JOINTS}")
        keys = [f"joints[{i}].name" for i, _ in _enumerate(joints)]
        names = [
            file.required(file.table(joint, f"joints[{i}]"), f"joints[{i}]", "name") for i, joint in _enumerate(joints)
        ]
    elif "explicit" in data:
        explicit = file.table(data["explicit"], "explicit")
        coordinates = file.required(explicit, "explicit", "coordinates")
        names = file.array(coordinates, "explicit.coordinates")
        if not names:
            raise file.error("explicit.coordinates", "expected at least one coordinate")
        if len(names) > MAX_JOINTS:
            raise file.error(
                "explicit.coordinates", f"{len(names)} coordinates: eectl analyses models of at most {MAX_JOINTS}"
            )
        keys = [f"explicit.coordinates[{i}]" for i, _ in _enumerate(names)]
    else:
        raise file.error("joints", "missing: describe the robot with [[joints]] or [explicit]")
    seen = {}
    for name, key in zip(names, keys):
        file.identifier(name, key)
        if name in seen:
            raise file.error(key, f"duplicate coordinate name {name!r} (also {seen[name]})")
        seen[name] = key
    for name, key in zip(names, keys):
        if name.startswith("d") and name[1:] in seen:
            raise file.error(key, f"{name!r} clashes with the velocity of coordinate {name[1:]!r}")
    return tuple(names)


def swept_parameters(robot: Robot, names) -> dict[sympy.Symbol, sympy.Expr]:
    """The other ``[parameters]`` of ``robot`` as expressions of the parameters ``names`` (a sweep):
    ``d2 = "l2/2"`` gives l2/2 when l2 is swept, its file value when it is not."""
    file = _File(str(robot.path))
    data = file.parse(file.read())
    kept = {name: sympy.Symbol(name, real=True) for name in names}
    resolved = _parameters(file, data, robot.coordinates, kept)
    return {sympy.Symbol(k, real=True): v for k, v in resolved if k not in kept}


def _parameters(file: _File, data: dict, coordinates, kept=None) -> tuple[tuple[str, sympy.Expr], ...]:
    """``[parameters]`` in file order, each resolved to an exact real number; ``kept`` (name -> Symbol)
    stay symbols, and the parameters defined from them expressions of them."""
    table = file.table(data.get("parameters", {}), "parameters")
    values = dict(kept or {})
    for name, raw in table.items():
        if name in values:
            continue
        key = f"parameters.{name}"
        file.identifier(name, key)
        if name in coordinates:
            raise file.error(key, f"{name!r} is already a joint coordinate")
        if name.startswith("d") and name[1:] in coordinates:
            raise file.error(key, f"{name!r} clashes with the velocity of coordinate {name[1:]!r}")
        value = file.expression(raw, key, names=values)
        if not value.is_real and not (kept and value.free_symbols):  # an expression of swept ones is real
            raise file.error(key, f"{_shorten(str(value))} is not a real number")
        values[name] = value
    return tuple(values.items())


def _joints(file: _File, tables: list) -> tuple[Joint, ...]:
    """``[[joints]]``, base to tip; link fields may use parameters only."""
    joints = []
    for i, table in _enumerate(tables):
        key = f"joints[{i}]"
        file.check_keys(table, key, _JOINT_KEYS)
        type_ = file.choice(file.required(table, key, "type"), f"{key}.type", _JOINT_TYPES)
        axis = file.expression(table.get("axis", 0), f"{key}.axis")
        file.real(axis, f"{key}.axis")
        if "range" in table:
            range_ = file.range(table["range"], f"{key}.range")
        else:
            range_ = (-math.pi, math.pi) if type_ == "revolute" else (-1.0, 1.0)
        link = _link(file, table.get("link"), f"{key}.link")
        joints.append(Joint(name=table["name"], type=type_, axis=axis, range=range_, link=link))
    return tuple(joints)


def _link(file: _File, table, key: str) -> Link:
    if table is None:
        raise file.error(f"{key}.mass", "missing required key (the mass of the link)")
    file.table(table, key)
    file.check_keys(table, key, _LINK_KEYS)
    mass = file.expression(file.required(table, key, "mass"), f"{key}.mass")
    mass_value = file.real(mass, f"{key}.mass", limit=math.inf)
    if mass_value < 0:
        raise file.error(f"{key}.mass", f"negative mass ({mass_value:g})")
    if mass_value == 0:
        raise file.error(f"{key}.mass", "the mass must be positive, got 0")
    if not MIN_MASS <= mass_value <= MAX_MASS:
        raise file.error(f"{key}.mass", f"mass {mass_value:.3g} kg is outside [{MIN_MASS:g}, {MAX_MASS:g}] kg")
    inertia = file.expression(table.get("inertia", 0), f"{key}.inertia")
    inertia_value = file.real(inertia, f"{key}.inertia")
    if inertia_value < 0:
        raise file.error(f"{key}.inertia", f"negative inertia ({inertia_value:g})")
    length = file.expression(table.get("length", 0), f"{key}.length")
    com = file.expression(table.get("com", 0), f"{key}.com")
    file.real(length, f"{key}.length")
    file.real(com, f"{key}.com")
    return Link(mass=mass, length=length, com=com, inertia=inertia)


def _actuation(file: _File, table, joints: tuple[Joint, ...]) -> Actuation:
    """``[actuation]``: ``inputs`` is "tip-force", "tip-wrench" or a list of distinct joint names."""
    file.table(table, "actuation")
    file.check_keys(table, "actuation", _ACTUATION_KEYS)
    inputs = table.get("inputs", "tip-force")
    names = tuple(j.name for j in joints)
    if isinstance(inputs, str):
        kind = file.choice(inputs, "actuation.inputs", _TIP_INPUTS)
        if kind == "tip-wrench" and all(j.type == "prismatic" for j in joints):
            raise file.error("actuation.inputs", "a tip moment Mz does no work on a chain of sliders: use tip-force")
        return Actuation(kind)
    if not isinstance(inputs, list):
        raise file.error("actuation.inputs", f"expected {' or '.join(map(repr, _TIP_INPUTS))} or a list of joint names")
    if not inputs:
        raise file.error("actuation.inputs", "expected at least one actuated joint")
    for i, name in _enumerate(inputs):
        key = f"actuation.inputs[{i}]"
        if file.string(name, key) not in names:
            raise file.error(key, f"unknown joint {_shorten(name)} (joints: {', '.join(names)})")
        if inputs.index(name) != i - 1:
            raise file.error(key, f"{name!r} is listed twice")
    return Actuation("joints", tuple(inputs))


def _input_names(file: _File, table: dict, coordinates: tuple[str, ...], m: int) -> tuple[str, ...]:
    """``explicit.input_names``: m distinct identifiers, F1..Fm by default."""
    if "input_names" not in table:
        return tuple(f"F{i}" for i in range(1, m + 1))
    names = file.array(table["input_names"], "explicit.input_names", m)
    for i, name in _enumerate(names):
        key = f"explicit.input_names[{i}]"
        try:
            check_name(file.string(name, key))
        except ExpressionError as exc:
            raise file.error(key, str(exc)) from None
        taken = set(coordinates) | {"d" + c for c in coordinates} | set(names[: i - 1])
        if name in taken or re.fullmatch(r"u[1-9][0-9]*|t", name):
            raise file.error(key, f"{name!r} already names a column of trajectory.csv")
    return tuple(names)


def _explicit(file: _File, table: dict, coordinates: tuple[str, ...]) -> ExplicitModel:
    """``[explicit]``: B(q) symmetric positive definite, U(q), p(q)."""
    file.check_keys(table, "explicit", _EXPLICIT_KEYS)
    n = len(coordinates)
    names = {**file.symbols, **{c: coordinate_symbol(c) for c in coordinates}}
    rows = file.required(table, "explicit", "inertia")
    if not isinstance(rows, list) or len(rows) != n:
        raise file.error("explicit.inertia", f"expected an {n} x {n} array (a row per coordinate)")
    entries = [
        [
            file.expression(x, f"explicit.inertia[{i}][{j}]", names)
            for j, x in _enumerate(file.array(row, f"explicit.inertia[{i}]", n))
        ]
        for i, row in _enumerate(rows)
    ]
    for i, row in _enumerate(entries):
        for j, entry in _enumerate(row):
            file.with_values(entry, f"explicit.inertia[{i}][{j}]")
    inertia = _symmetric(file, entries)
    tasks = file.array(file.required(table, "explicit", "task"), "explicit.task")
    if not tasks:
        raise file.error("explicit.task", "expected at least one task coordinate")
    task = tuple(file.expression(x, f"explicit.task[{i}]", names) for i, x in _enumerate(tasks))
    for i, x in _enumerate(task):
        file.with_values(x, f"explicit.task[{i}]")
    if "ranges" in table:
        pairs = file.array(table["ranges"], "explicit.ranges", n)
        ranges = tuple(file.range(x, f"explicit.ranges[{i}]") for i, x in _enumerate(pairs))
    else:
        ranges = ((-math.pi, math.pi),) * n
    _check_positive_definite(file, inertia, coordinates, ranges)
    potential = file.expression(table.get("potential", "0"), "explicit.potential", names)
    file.with_values(potential, "explicit.potential")
    return ExplicitModel(
        coordinates=coordinates,
        inertia=inertia,
        potential=potential,
        task=task,
        ranges=ranges,
        input_names=_input_names(file, table, coordinates, len(task)),
    )


def _symmetric(file: _File, entries: list[list[sympy.Expr]]) -> sympy.ImmutableMatrix:
    """B from its entries, refused unless B = B^T; the lower triangle is taken from the upper."""
    n = len(entries)
    for i in range(n):
        for j in range(i + 1, n):
            difference = entries[i][j] - entries[j][i]
            if sympy.expand(difference) != 0 and sympy.simplify(difference) != 0:
                raise file.error(
                    f"explicit.inertia[{i + 1}][{j + 1}]",
                    f"the inertia is not symmetric: {_shorten(str(entries[i][j]))} here but "
                    f"{_shorten(str(entries[j][i]))} at [{j + 1}][{i + 1}]",
                )
    return sympy.ImmutableMatrix(n, n, lambda i, j: entries[min(i, j)][max(i, j)])


def _check_positive_definite(file: _File, inertia, coordinates, ranges) -> None:
    """Refuse B(q) that is singular, or not positive definite, at the checked configurations.

    Checked at `eectl.model.inertia.inertia_configurations` (a grid of the ranges and
    pseudo-random configurations of a fixed seed, so a file is always judged the same way);
    the message says so.  Positive definiteness between these points is not proved.
    """
    B = sympy.ImmutableMatrix(inertia.xreplace(file.values))
    q = inertia_configurations(B, coordinates, ranges)
    try:
        matrices = numpy.moveaxis(lambdify([B], [coordinate_symbol(c) for c in coordinates])(*q.T)[0], -1, 0)
    except (TypeError, ValueError, ZeroDivisionError, OverflowError):
        raise file.error("explicit.inertia", "not a real matrix at the checked configurations") from None
    problem = inertia_problem(matrices, q)
    if problem:
        raise file.error("explicit.inertia", problem)


def _steer(file: _File, table, coordinates: tuple[str, ...], m: int) -> SteerDefaults:
    """``[steer]``: defaults for ``eectl steer``, as Python floats and tuples."""
    file.table(table, "steer")
    file.check_keys(table, "steer", _STEER_KEYS)
    n = len(coordinates)
    values = {}
    for name in ("start", "start_velocity", "goal"):
        if name in table:
            values[name] = file.numbers(table[name], f"steer.{name}", n, "one per coordinate")
    for name in ("max_accel", "phase1_gain"):
        if name in table:
            values[name] = file.numbers(table[name], f"steer.{name}", m, "one per input")
            for i, x in _enumerate(values[name]):
                if x <= 0:
                    raise file.error(f"steer.{name}[{i}]", f"must be positive, got {x:g}")
    if "cycle_time" in table:
        values["cycle_time"] = file.number(table["cycle_time"], "steer.cycle_time")
        if values["cycle_time"] <= 0:
            raise file.error("steer.cycle_time", f"must be positive, got {values['cycle_time']:g}")
    if "passive" in table:
        values["passive"] = _passive(file, table["passive"], coordinates, n - m)
    return SteerDefaults(**values)


def _passive(file: _File, names, coordinates: tuple[str, ...], count: int) -> tuple[str, ...]:
    file.array(names, "steer.passive")
    for i, name in _enumerate(names):
        key = f"steer.passive[{i}]"
        if file.string(name, key) not in coordinates:
            known = ", ".join(coordinates)
            raise file.error(key, f"unknown coordinate {name!r} (coordinates: {known})")
        if names.index(name) != i - 1:
            raise file.error(key, f"{name!r} is listed twice")
    if len(names) != count:
        raise file.error(
            "steer.passive",
            f"expected n - m = {count} passive coordinate names, got {len(names)}",
        )
    return tuple(names)
