"""Schemas of the documents eectl reads back from its cache.

A cached entry is trusted only after it validates here: its types, its ranges
and its shapes (a robot name that is a folder name, coordinate names that are
identifiers, numbers that are finite).  An entry that fails is a cache miss.
Strings in a document are data only: they are shown (autoescaped) or written
back into JSON, never parsed as Python or sympy.

A schema is a plain Python value: a class below, or a dict (a table with
exactly those keys; a key ending in ``?`` may be absent).  Importing this
module needs neither sympy nor numpy, so that a warm run stays light.
"""

from __future__ import annotations

import math
import re


class Invalid(ValueError):
    """A document that does not match its schema (the message says where)."""


#: Nesting and size bounds of any value read back.
MAX_DEPTH = 64
MAX_TEXT = 10_000_000
MAX_ITEMS = 10_000_000


class Str:
    def __init__(self, pattern: str | None = None):
        self.pattern = re.compile(pattern) if pattern else None

    def check(self, value, where):
        if not isinstance(value, str) or len(value) > MAX_TEXT:
            raise Invalid(f"{where}: expected a string")
        if self.pattern and not self.pattern.fullmatch(value):
            raise Invalid(f"{where}: {value[:40]!r} is not of the expected form")


class Num:
    """A finite number (int or float, not bool) in [lo, hi]."""

    def __init__(self, lo=-math.inf, hi=math.inf, integer=False):
        self.lo, self.hi, self.integer = lo, hi, integer

    def check(self, value, where):
        kinds = (int,) if self.integer else (int, float)
        if isinstance(value, bool) or not isinstance(value, kinds) or not math.isfinite(value):
            raise Invalid(f"{where}: expected a finite {'integer' if self.integer else 'number'}")
        if not self.lo <= value <= self.hi:
            raise Invalid(f"{where}: {value} is outside [{self.lo}, {self.hi}]")


class Const:
    """One of the given values (strings, booleans, None)."""

    def __init__(self, *values):
        self.values = values

    def check(self, value, where):
        if not any(value is v or (type(value) is type(v) and value == v) for v in self.values):
            raise Invalid(f"{where}: {str(value)[:40]!r} is not one of {self.values}")


class List:
    def __init__(self, item, length: int | None = None):
        self.item, self.length = item, length

    def check(self, value, where):
        if not isinstance(value, list) or len(value) > MAX_ITEMS:
            raise Invalid(f"{where}: expected a list")
        if self.length is not None and len(value) != self.length:
            raise Invalid(f"{where}: expected {self.length} entries, got {len(value)}")
        for i, x in enumerate(value):
            validate(x, self.item, f"{where}[{i}]")


class Map:
    """A table with any keys matching ``key`` and values matching ``value``."""

    def __init__(self, key, value):
        self.key, self.value = key, value

    def check(self, value, where):
        if not isinstance(value, dict):
            raise Invalid(f"{where}: expected a table")
        for k, v in value.items():
            validate(k, self.key, f"{where} key")
            validate(v, self.value, f"{where}.{k}")


class AnyOf:
    def __init__(self, *options):
        self.options = options

    def check(self, value, where):
        problems = []
        for option in self.options:
            try:
                return validate(value, option, where)
            except Invalid as error:
                problems.append(str(error))
        raise Invalid(problems[-1] if len(problems) == 1 else f"{where}: matches none of its forms ({problems[0]})")


class Json:
    """Any plain JSON value (strings, finite numbers, booleans, null, lists, tables) of bounded depth."""

    def check(self, value, where, depth=0):
        if depth > MAX_DEPTH:
            raise Invalid(f"{where}: nested too deeply")
        if isinstance(value, dict):
            for k, v in value.items():
                Str().check(k, f"{where} key")
                self.check(v, f"{where}.{k}", depth + 1)
        elif isinstance(value, list):
            for i, v in enumerate(value):
                self.check(v, f"{where}[{i}]", depth + 1)
        elif isinstance(value, float) and not math.isfinite(value):
            raise Invalid(f"{where}: not finite")
        elif value is not None and not isinstance(value, (str, int, float, bool)):
            raise Invalid(f"{where}: not a JSON value")


def validate(value, schema, where: str = "document"):
    """Raise :class:`Invalid` unless ``value`` matches ``schema``."""
    if isinstance(schema, dict):
        if not isinstance(value, dict):
            raise Invalid(f"{where}: expected a table")
        required = {k for k in schema if not k.endswith("?")}
        known = {k.rstrip("?"): s for k, s in schema.items()}
        for k in required - value.keys():
            raise Invalid(f"{where}.{k}: missing")
        for k, v in value.items():
            if k not in known:
                raise Invalid(f"{where}.{k}: unknown key")
            validate(v, known[k], f"{where}.{k}")
    else:
        schema.check(value, where)


def is_valid(value, schema) -> bool:
    try:
        validate(value, schema)
    except (Invalid, RecursionError):
        return False
    return True


# ---------------------------------------------------------------------------- the documents

NAME = Str(r"[A-Za-z_][A-Za-z0-9_]*")
ROBOT_NAME = Str(r"[A-Za-z0-9_-]+")
TEXT = Str()
HASH = Str(r"[0-9a-f]{64}")
BOOL = Const(True, False)
NUMBER = Num()
NUMBERS = List(NUMBER)
INTEGER = Num(integer=True)
FRACTION = Num(0.0, 1.0)
OPTIONAL_NUMBER = AnyOf(Const(None), NUMBER)
FORM = Const("caplygin", "triangular", "general")
VERDICT = Const("holds", "holds generically", "holds on part", "inconclusive")
OPTIONAL_TEXT = AnyOf(Const(None), TEXT)
SYMBOLIC = {"str": TEXT, "latex": TEXT}
SYMBOLIC_MATRIX = {"str": List(List(TEXT)), "latex": TEXT}
GRID = {"coordinates": List(NAME), "points_per_coordinate": Num(1, 1e9, True), "points": Num(0, 1e12, True)}

_SWEEP = {  # condition (26) over the grid, in the inputs of (8) or after an input change
    "available": Const(True),
    "condition": TEXT,
    "j": Num(1, 64, True),
    "k": Num(1, 64, True),
    "fraction_holds": FRACTION,
    "fraction_singular": FRACTION,
    "verdict": VERDICT,
    "exceptional_set": OPTIONAL_TEXT,
    "verdict_reason": TEXT,
    "grid": GRID,
}
_UNAVAILABLE = {"available": Const(False), "verdict": VERDICT, "explanation": TEXT}
_ACCESSIBILITY = {
    "generic_rank": INTEGER,
    "state_dimension": INTEGER,
    "fraction_full_rank": FRACTION,
    "points": INTEGER,
    "verdict": Const("accessible", "accessible off a thin set", "not accessible", "undecided"),
}
_STLC = AnyOf(
    {
        **_SWEEP,
        "equilibria": TEXT,
        "pairs": List(
            {
                "j": Num(1, 64, True),
                "k": Num(1, 64, True),
                "fraction_holds": FRACTION,
                "verdict": VERDICT,
                "exceptional_set": OPTIONAL_TEXT,
            }
        ),
        "accessibility_rank": List({"q": NUMBERS, "rank": INTEGER, "state_dimension": INTEGER}),
        "accessibility": _ACCESSIBILITY,
    },
    {**_UNAVAILABLE, "accessibility?": _ACCESSIBILITY},
)
_INPUT_CHANGE = AnyOf(
    {
        **_SWEEP,
        "T": AnyOf(Const(None), List(NUMBERS)),
        "sample_q": AnyOf(Const(None), NUMBERS),
        "psi_at_sample": AnyOf(Const(None), List(NUMBERS)),
        "explanation": TEXT,
        "det_psi?": TEXT,
        "det_psi_note?": TEXT,
    },
    _UNAVAILABLE,
)
_RANK_CONDITION = {
    "determinant": SYMBOLIC,
    "equation": AnyOf(Const(None), TEXT),
    "everywhere": BOOL,
    "solutions": Map(NAME, NUMBERS),
}
_PARTITION = AnyOf(
    {
        "passive": List(NAME),
        "active": List(NAME),
        "admissible": Const(True),
        "rank_condition": _RANK_CONDITION,
        "assumption1": BOOL,
        "assumption1_detail": TEXT,
        "form": FORM,
        "form_summary": TEXT,
        "reasons": List({"id": TEXT, "statement": TEXT, "holds": BOOL}),
        "f_tilde": List(TEXT),
        "G_tilde": List(List(TEXT)),
        "f_tilde_latex": TEXT,
        "G_tilde_latex": TEXT,
        "G_tilde_factors": List(List({"coefficient": TEXT, "function": TEXT})),
        "psi": AnyOf(Const(None), Map(Str(r"[0-9]+,[0-9]+"), TEXT)),
        "psi_latex?": Map(Str(r"[0-9]+,[0-9]+"), TEXT),
        "large_entries?": List(
            {
                "entry": TEXT,
                "terms": INTEGER,
                "factors": List(TEXT),
                "remaining_terms": INTEGER,
                "numerator_on_grid": TEXT,
                "grid_points": INTEGER,
            }
        ),
        "stlc": _STLC,
        "stlc_input_change": _INPUT_CHANGE,
        "brockett": {"necessary_condition_holds": BOOL, "verdict": TEXT},
        "decisions": Map(NAME, TEXT),
    },
    {
        "passive": List(NAME),
        "active": List(NAME),
        "admissible": Const(False),
        "rank_condition": _RANK_CONDITION,
        "note": TEXT,
    },
)

ANALYSIS = {
    "eectl_version": TEXT,
    "robot": ROBOT_NAME,
    "title": TEXT,
    "source": TEXT,
    "robot_file": TEXT,
    "content_hash": HASH,
    "options": {"grid": Num(2, 1e6, True), "passive": AnyOf(Const(None), List(NAME)), "symbolic": BOOL},
    "n": Num(1, 64, True),
    "m": Num(1, 64, True),
    "coordinates": List(NAME),
    "velocities": List(NAME),
    "parameters": Map(NAME, TEXT),
    "plane": Const("horizontal", "vertical"),
    "B": SYMBOLIC_MATRIX,
    "c": SYMBOLIC_MATRIX,
    "e": SYMBOLIC_MATRIX,
    "J": SYMBOLIC_MATRIX,
    "partitions": List(_PARTITION),
}

_STATE = {"q": NUMBERS, "qd": NUMBERS}
STEER = {
    "eectl_version": TEXT,
    "robot": ROBOT_NAME,
    "robot_file": TEXT,
    "content_hash": HASH,
    "coordinates": List(NAME),
    "active": List(NAME),
    "passive": List(NAME),
    "form": FORM,
    "partition_choice": {
        "chosen": List(NAME),
        "reason": TEXT,
        "candidates": List(
            {"passive": List(NAME), "form": FORM, "margin": OPTIONAL_NUMBER, "problem": AnyOf(Const(None), TEXT)}
        ),
    },
    "options": {
        "start": NUMBERS,
        "start_velocity": NUMBERS,
        "goal": NUMBERS,
        "passive": AnyOf(Const(None), List(NAME)),
        "cycle_time": Num(0),
        "max_accel": NUMBERS,
        "phase1_gain": NUMBERS,
        "dt": Num(0),
        "fastest": BOOL,
        "cycle_time_used": Num(0),
    },
    "start": _STATE,
    "goal": _STATE,
    "segments": List({"t0": NUMBER, "t1": NUMBER, "u": NUMBERS, "phase": Const(1, 2), "passive?": List(NAME)}),
    "cycles": List(
        {
            "t0": NUMBER,
            "duration": Num(0),
            "U": NUMBERS,
            "velocity_change": NUMBER,
            "position_change": NUMBER,
            "sides": Map(NAME, NUMBER),
            "skew?": Num(0.0, 1.0),
        }
    ),
    "phase1_time": Num(0),
    "total_time": Num(0),
    "after_phase1": _STATE,
    "predicted_final_state": _STATE,
    "final_state": _STATE,
    "final_error": Num(0),
    "max_force": Num(0),
    "min_normalized_det": Num(0),
    "velocity_change_curve": AnyOf(
        Const(None),
        {
            "U1": NUMBER,
            "U2": NUMBERS,
            "velocity_change": List(OPTIONAL_NUMBER),
            "U2_star": NUMBER,
            "omitted": TEXT,
        },
    ),
    "execution?": {
        "plant": AnyOf(Const(None), {"robot": ROBOT_NAME, "content_hash": HASH}),
        "noise": Num(0),
        "seed": Num(0, integer=True),
        "sampled": BOOL,
        "replan?": {
            "tolerance": Num(0),
            "max_cycles": Num(1, integer=True),
            "reached": BOOL,
            "stopped": AnyOf(Const(None), TEXT),
            "history": List({"t": Num(0), "after": TEXT, "error": Num(0), "largest_measured": Num(0)}),
            "open_loop_error": Num(0),
        },
        "final_state": _STATE,
        "final_error": Num(0),
        "max_force": Num(0),
    },
}


class TrajectoryCsv:
    """trajectory.csv text: the header of steer.json's coordinates, then rows of finite numbers."""

    _ROW = re.compile(r"[-+0-9.eE]+(,[-+0-9.eE]+)*")

    def check(self, value, where):
        Str().check(value, where)
        lines = value.split("\n")
        if len(lines) < 3 or lines[-1] != "":
            raise Invalid(f"{where}: expected a header, rows and a final newline")
        width = len(lines[0].split(","))
        for i, line in enumerate(lines[1:-1], start=2):
            if not self._ROW.fullmatch(line) or line.count(",") != width - 1:
                raise Invalid(f"{where}: line {i} is not a row of {width} numbers")
            try:
                if not all(math.isfinite(float(x)) for x in line.split(",")):
                    raise ValueError
            except ValueError:
                raise Invalid(f"{where}: line {i} is not a row of finite numbers") from None


def trajectory_header(coordinates, m: int) -> str:
    """The header row of trajectory.csv (the spec's column names)."""
    names = list(coordinates)
    return ",".join(["t", *names, *("d" + x for x in names), *(f"u{i + 1}" for i in range(m)), "Fx", "Fy"])


class SteerEntry:
    """A cached plan: ``{"steer": steer.json, "trajectory_csv": text, "timing": seconds by step}``, the CSV's
    header matching the plan."""

    def check(self, value, where):
        validate(value, {"steer": STEER, "trajectory_csv": TrajectoryCsv(), "timing": Map(NAME, Num(0))}, where)
        doc = value["steer"]
        header = trajectory_header(doc["coordinates"], len(doc["active"]))
        if value["trajectory_csv"].split("\n", 1)[0] != header:
            raise Invalid(f"{where}.trajectory_csv: the header does not match the plan's coordinates")
        if not set(doc["active"]) | set(doc["passive"]) <= set(doc["coordinates"]):
            raise Invalid(f"{where}.steer: a partition names an unknown coordinate")


class AnalysisDocument:
    """ANALYSIS, and every partition's names among the coordinates."""

    def check(self, value, where):
        validate(value, ANALYSIS, where)
        coordinates = set(value["coordinates"])
        if len(value["coordinates"]) != value["n"]:
            raise Invalid(f"{where}.coordinates: expected n = {value['n']} names")
        for i, part in enumerate(value["partitions"]):
            if not set(part["passive"]) | set(part["active"]) <= coordinates:
                raise Invalid(f"{where}.partitions[{i}]: names an unknown coordinate")


_MAP_VALUES = List(AnyOf(NUMBER, BOOL, Const(None), Json()))
FIGURE_DATA = {
    "units": Map(NAME, Const("m", "rad", "")),
    "unit_xy": Const("m", ""),
    "maps": Map(
        Str(r"[A-Za-z0-9_,]+"),
        {
            "coordinates": List(NAME),
            "axes": List(NUMBERS),
            "singular": Json(),
            "holds": Map(Str(r"[0-9]+,[0-9]+"), Json()),
            "det_psi": Json(),
            "psi": Map(Str(r"[0-9]+,[0-9]+"), Json()),
        },
    ),
    "sketch": AnyOf(
        Const(None),
        {
            "q": NUMBERS,
            "points": List(NUMBERS),
            "joints": List({"name": NAME, "type": Const("prismatic", "revolute")}),
            "directions": List(AnyOf(Const(None), NUMBERS)),
        },
    ),
    "arm": AnyOf(
        Const(None),
        {
            "frames": Json(),
            "path": List(NUMBERS),
            "corners": List(NUMBERS),
            "motion": {"t": NUMBERS, "frames": Json(), "path": List(NUMBERS)},
        },
    ),
}

#: The Reproduction section's data (eectl.reproduction): strings shown in the report, booleans, numbers.
REPRODUCTION = AnyOf(
    {"robot": Const("ppr", "prr"), "missing": List(TEXT), "mismatch?": TEXT},
    {
        "robot": Const("ppr", "prr"),
        "missing": List(TEXT, 0),
        "entries": List(
            {
                "id": TEXT,
                "section": TEXT,
                "equation": TEXT,
                "quantity": TEXT,
                "parameters": TEXT,
                "printed": TEXT,
                "computed": TEXT,
                "source": TEXT,
                "comparison": TEXT,
                "reproduced": BOOL,
                "agrees_with_reference": BOOL,
                "recorded_reproduced": BOOL,
                "note": TEXT,
            }
        ),
        "partitions": List(
            {
                "robot": TEXT,
                "qb": TEXT,
                "qa": TEXT,
                "field": TEXT,
                "reference": TEXT,
                "computed": TEXT,
                "agrees": BOOL,
                "source": TEXT,
            }
        ),
        "sect61": List(
            {
                "id": TEXT,
                "section": TEXT,
                "equation": TEXT,
                "quantity": TEXT,
                "printed": NUMBER,
                "tolerance": NUMBER,
                "computed": NUMBER,
                "variant": NUMBER,
                "reproduced": BOOL,
                "variant_reproduces": BOOL,
                "agrees_with_reference": BOOL,
                "recorded_reproduced": BOOL,
                "note": TEXT,
            }
        ),
        "counts": Map(NAME, Num(0, 1e9, True)),
    },
)


class StudyDocument:
    """robustness.json or sweep.json of ``kind``: its robot, the file's hash and the rest plain JSON."""

    def __init__(self, *required: str):
        self.required = ("robot", "content_hash", *required)

    def check(self, value, where):
        Json().check(value, where)
        if not isinstance(value, dict):
            raise Invalid(f"{where}: expected a table")
        for key in self.required:
            if key not in value:
                raise Invalid(f"{where}.{key}: missing")
        ROBOT_NAME.check(value["robot"], f"{where}.robot")
        HASH.check(value["content_hash"], f"{where}.content_hash")


ROBUSTNESS_DOCUMENT = StudyDocument("perturb", "trials", "open_loop", "results")
SWEEP_DOCUMENT = StudyDocument("parameters", "points")
