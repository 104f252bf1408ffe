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

import itertools
import math
import re

from eectl.limits import MAX_SAMPLES


class Invalid(ValueError):
    """A document that does not match its schema (the message says where)."""


#: Nesting and size bounds of any value read back.
MAX_DEPTH = 64
MAX_TEXT = 10_000_000
MAX_ITEMS = 10_000_000


class Str:
    """A string of at most ``limit`` characters, of the form ``pattern`` when given."""

    def __init__(self, pattern: str | None = None, limit: int = MAX_TEXT):
        self.pattern = re.compile(pattern) if pattern else None
        self.limit = limit

    def check(self, value, where):
        if not isinstance(value, str) or len(value) > self.limit:
            raise Invalid(f"{where}: expected a string of at most {self.limit} characters")
        if self.pattern and not self.pattern.fullmatch(value):
            raise Invalid(f"{where}: {value[:40]!r} is not of the expected form")


class Num:
    """A finite number (int or float, not bool) in [lo, hi]."""

    def __init__(self, lo=-math.inf, hi=math.inf, integer=False):
        self.lo, self.hi, self.integer = lo, hi, integer

    def check(self, value, where):
        kinds = (int,) if self.integer else (int, float)
        finite = not isinstance(value, float) or math.isfinite(value)  # an int of any size is finite
        if isinstance(value, bool) or not isinstance(value, kinds) or not finite:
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

#: Names are bounded: a coordinate's or a parameter's (longer ones fit in no expression of a file,
#: at most 2000 characters) and a robot's (a folder name, at most 255 bytes on common file systems).
NAME = Str(r"[A-Za-z_][A-Za-z0-9_]*", limit=1000)
ROBOT_NAME = Str(r"[A-Za-z0-9_-]+", limit=255)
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
    "reason?": TEXT,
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
_PARAMETER_CONDITIONS = List(
    {
        "decision": TEXT,
        "statement": TEXT,
        "equation": TEXT,
        "effect": TEXT,
        "holds_at_file": BOOL,
        "method": TEXT,
        "excluded_factors?": List(TEXT),
    }
)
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
        "parameter_conditions?": _PARAMETER_CONDITIONS,
    },
    {
        "passive": List(NAME),
        "active": List(NAME),
        "admissible": Const(False),
        "rank_condition": _RANK_CONDITION,
        "note": TEXT,
        "parameter_conditions?": _PARAMETER_CONDITIONS,
    },
)

ANALYSIS = {
    "eectl_version": TEXT,
    "robot": ROBOT_NAME,
    "title": TEXT,
    "source": TEXT,
    "robot_file": TEXT,
    "content_hash": HASH,
    "options": {
        "grid": Num(2, 1e6, True),
        "passive": AnyOf(Const(None), List(NAME)),
        "symbolic": BOOL,
        "conditions?": Const(True),
    },
    "n": Num(1, 64, True),
    "m": Num(1, 64, True),
    "inputs": List(NAME),
    "coordinates": List(NAME),
    "velocities": List(NAME),
    "parameters": Map(NAME, TEXT),
    "condition_parameters?": List(TEXT),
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
    "inputs": List(NAME),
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
    "effort": {
        "status": Const("reached"),
        "model_evaluations": Num(0),
        "allowed": {"shooting": Num(0), "crossing": Num(0), "choice?": Num(0)},
    },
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
    """trajectory.csv text: the header of steer.json's coordinates, then rows of finite numbers,
    at most a row per sample of `eectl.limits.MAX_SAMPLES` and the start."""

    _ROW = re.compile(r"[-+0-9.eE]+(,[-+0-9.eE]+)*")

    def check(self, value, where):
        Str(limit=(MAX_SAMPLES + 2) * 1000).check(value, where)  # rows of at most 1000 characters
        lines = value.split("\n")
        if len(lines) < 3 or lines[-1] != "" or len(lines) > MAX_SAMPLES + 3:
            raise Invalid(f"{where}: expected a header, at most {MAX_SAMPLES + 1} rows and a final newline")
        width = len(lines[0].split(","))
        for i, line in enumerate(lines[1:-1], start=2):
            if len(line) > 1000 or not self._ROW.fullmatch(line) or line.count(",") != width - 1:
                raise Invalid(f"{where}: line {i} is not a row of {width} numbers")
            try:
                if not all(math.isfinite(float(x)) for x in line.split(",")):
                    raise ValueError
            except ValueError:
                raise Invalid(f"{where}: line {i} is not a row of finite numbers") from None


def trajectory_header(coordinates, inputs) -> str:
    """The header row of trajectory.csv (the spec's column names): t, q, q', u1..um of (8), the inputs."""
    names = list(coordinates)
    return ",".join(["t", *names, *("d" + x for x in names), *(f"u{i + 1}" for i in range(len(inputs))), *inputs])


class SteerEntry:
    """A cached plan: ``{"steer": steer.json, "trajectory_csv": text, "timing": seconds by step}``, the CSV's
    header matching the plan."""

    def check(self, value, where):
        validate(value, {"steer": STEER, "trajectory_csv": TrajectoryCsv(), "timing": Map(NAME, Num(0))}, where)
        doc = value["steer"]
        header = trajectory_header(doc["coordinates"], doc["inputs"])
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
        if len(value["inputs"]) != value["m"]:
            raise Invalid(f"{where}.inputs: expected m = {value['m']} names")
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
            "joints": List({"name": NAME, "type": Const("prismatic", "revolute"), "actuated?": BOOL}),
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

#: One typeset formula (eectl.reporting.typeset.Drawing): its glyphs and the drawing, markup that goes
#: into the page as it is, so only ziamath's own forms pass: <symbol>, <path>, <use> and <rect>
#: elements with the attributes ziamath writes, numbers and names as values, hrefs to a glyph of the
#: same drawing's ids (no script, no event handler, no URL).
_SVG_ID = r"[A-Za-z][\w-]*"
_SVG_MARKUP = (
    r'(?:<(?:symbol|path|use|rect)(?:\s+(?:x|y|width|height|fill|id|viewBox|d)="[-\w. ]*"'
    rf'|\s+href="#{_SVG_ID}")*\s*/?>|</symbol>)*'
)
MATH_DRAWING = {
    "symbols": Map(Str(_SVG_ID, limit=200), Str(_SVG_MARKUP)),
    "body": Str(_SVG_MARKUP),
    "x0": NUMBER,
    "width": Num(0.0),
    "ascent": NUMBER,
    "descent": NUMBER,
}

#: The Reproduction section's data (eectl.reporting.reproduction): strings shown in the report, booleans, numbers.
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


#: A message kept as it came (an exception's text): only ever written back into JSON.
MESSAGE = Str(limit=10_000)
OPTIONAL_DISTANCE = AnyOf(Const(None), Num(0))
OPTIONAL_COUNT = AnyOf(Const(None), Num(0, integer=True))
OPTIONAL_VERDICT = AnyOf(Const(None), VERDICT)

_RUN = {"error": OPTIONAL_DISTANCE, "largest": OPTIONAL_DISTANCE, "failed?": MESSAGE}
_DISTRIBUTION = {
    "median": OPTIONAL_DISTANCE,
    "p95": OPTIONAL_DISTANCE,
    "worst": OPTIONAL_DISTANCE,
    "within_tolerance": FRACTION,
    "failed": Num(0, integer=True),
}
#: robustness.json (`eectl.studies.robustness.robustness`); ``replanned`` and ``max_cycles`` with --replan.
ROBUSTNESS = {
    "robot": ROBOT_NAME,
    "content_hash": HASH,
    "task": {"start": _STATE, "goal": _STATE, "passive": List(NAME), "nominal_error": Num(0)},
    "perturb": Num(0, 0.5),
    "trials": Num(1, 10_000_000, True),
    "seed": Num(0, integer=True),
    "factors": List(Str(r"(mass|inertia|length) of [A-Za-z_][A-Za-z0-9_]*", limit=1010)),
    "tolerance": Num(1e-12, 1),
    "open_loop": _DISTRIBUTION,
    "results": List(
        {
            "trial": Num(0, integer=True),
            "factors": List(Num(0.5, 1.5)),
            "open_loop": _RUN,
            "replanned?": {**_RUN, "reached": BOOL, "cycles": OPTIONAL_COUNT},
        }
    ),
    "max_cycles?": Num(1, 1000, True),
    "replanned?": {
        **_DISTRIBUTION,
        "cycles": {"median": OPTIONAL_DISTANCE, "p95": OPTIONAL_DISTANCE, "max": OPTIONAL_COUNT},
    },
}

_SWEPT_EXACT = AnyOf(
    {"admissible": Const(False)},
    {"admissible": Const(True), "form": FORM, "condition26": OPTIONAL_VERDICT, "input_change": OPTIONAL_VERDICT},
)
_SWEPT_COMMON = {"passive": List(NAME), "singular": FRACTION, "exact?": _SWEPT_EXACT}
_SWEPT_PARTITION = AnyOf(
    {**_SWEPT_COMMON, "admissible": Const(False)},
    {
        **_SWEPT_COMMON,
        "admissible": Const(True),
        "form": FORM,
        "condition26": FRACTION,
        "pair": List(Num(1, 64, True), 2),
        "input_change?": FRACTION,
    },
    {
        **_SWEPT_COMMON,
        "admissible": Const(True),
        "form": FORM,
        "condition26": Const(None),
        "input_change": Const(None),
        "note": Str(limit=200),
    },
)
#: sweep.json (`eectl.studies.sweep.sweep`): a point per element of the product of the parameters' values.
SWEEP = {
    "robot": ROBOT_NAME,
    "content_hash": HASH,
    "parameters": List(
        {"name": Str(r"[A-Za-z_][A-Za-z0-9_]*(?:\.[A-Za-z_]+)?", limit=1010), "values": List(NUMBER)}  # as --param
    ),
    "exact": BOOL,
    "configuration_grid": {"coordinates": List(NAME), "points_per_coordinate": Num(2, 1e6, True)},
    "tolerances": {"psi_zero": Num(0, 1), "singular": Num(0, 1), "form_dependence": Num(0, 1)},
    "points": List({"values": NUMBERS, "partitions": List(_SWEPT_PARTITION)}),
}


class RobustnessDocument:
    """ROBUSTNESS, with a result per trial in order, each of a factor per name in [1 - P, 1 + P],
    re-planned runs exactly with --replan, and a run's error None exactly when it failed."""

    def check(self, value, where):
        validate(value, ROBUSTNESS, where)
        results, perturb = value["results"], value["perturb"]
        replanned = "replanned" in value
        if ("max_cycles" in value) != replanned:
            raise Invalid(f"{where}: max_cycles and replanned come together")
        if len(results) != value["trials"]:
            raise Invalid(f"{where}.results: expected {value['trials']} trials, got {len(results)}")
        if max(value["open_loop"]["failed"], value.get("replanned", {}).get("failed", 0)) > value["trials"]:
            raise Invalid(f"{where}: more failed trials than trials")
        for i, result in enumerate(results):
            at = f"{where}.results[{i}]"
            if result["trial"] != i or ("replanned" in result) != replanned:
                raise Invalid(f"{at}: not trial {i} of this study")
            if len(result["factors"]) != len(value["factors"]):
                raise Invalid(f"{at}.factors: expected {len(value['factors'])} factors")
            if not all(abs(k - 1) <= perturb * (1 + 1e-12) for k in result["factors"]):
                raise Invalid(f"{at}.factors: a factor outside [1 - perturb, 1 + perturb]")
            for run in ("open_loop", "replanned") if replanned else ("open_loop",):
                r = result[run]
                if not (r["error"] is None) == (r["largest"] is None) == ("failed" in r):
                    raise Invalid(f"{at}.{run}: the error is missing exactly when the run failed")
        task = value["task"]
        if len({len(task[s][x]) for s in ("start", "goal") for x in ("q", "qd")}) != 1:
            raise Invalid(f"{where}.task: the states' lengths differ")


class SweepDocument:
    """SWEEP, with the points the product of the parameters' values in order, every point of the
    same partitions, the input-change fraction at every measured point or none, and the exact
    findings exactly with ``exact``."""

    def check(self, value, where):
        validate(value, SWEEP, where)
        params, points = value["parameters"], value["points"]
        names = [p["name"] for p in params]
        if not names or len(set(names)) != len(names):
            raise Invalid(f"{where}.parameters: expected distinct names")
        if not all(p["values"] and p["values"] == sorted(p["values"]) for p in params):
            raise Invalid(f"{where}.parameters: expected values from LO up to HI")
        if len(set(value["configuration_grid"]["coordinates"])) != len(value["configuration_grid"]["coordinates"]):
            raise Invalid(f"{where}.configuration_grid: a coordinate twice")
        if len(points) != math.prod(len(p["values"]) for p in params):
            raise Invalid(f"{where}.points: not one per element of the grid of the parameters")
        first = [p["passive"] for p in points[0]["partitions"]]
        measured = [p for point in points for p in point["partitions"] if p.get("condition26") is not None]
        if len({"input_change" in p for p in measured}) > 1:  # the input-change test is for m = 2
            raise Invalid(f"{where}.points: the input-change fraction at some points only")
        for i, (point, values) in enumerate(zip(points, itertools.product(*(p["values"] for p in params)))):
            if point["values"] != list(values):
                raise Invalid(f"{where}.points[{i}].values: not the grid's point {i}")
            if [p["passive"] for p in point["partitions"]] != first or not first:
                raise Invalid(f"{where}.points[{i}].partitions: not those of the other points")
            if any(("exact" in p) != value["exact"] for p in point["partitions"]):
                raise Invalid(f"{where}.points[{i}]: exact findings without exact, or missing")
