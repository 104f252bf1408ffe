"""Property tests over random planar chains (issue 5, part 6).

Hypothesis draws planar serial chains of 3 to 5 joints (random joint types,
axes that are multiples of pi/4 or arbitrary floats, masses in [0.2, 3],
lengths in [0.2, 2], centres of mass in [0, length], inertias in [0.01, 1],
written as TOML numbers or as expressions over a ``[parameters]`` table,
horizontal or vertical plane), writes the TOML text to a file and checks
the invariants of the model (3) and of the feedback (7):

* loading never crashes: a valid chain loads, a broken one raises RobotFileError;
* B(q) is exactly symmetric and numerically positive definite, and it is
  the kinetic energy of the spec's kinematics (an independent numeric check);
* dB/dt - 2C is skew-symmetric and C q' = c, decided exactly with ``is_zero``
  (at most about a second for 5 joints, so no numeric fallback is needed);
* the feedback (7) gives q_a'' = u on the full model for every choice of q_b
  (3-joint chains only: ``linearize`` of a random 4-joint chain takes 25-100 s
  per choice, almost all of it in the normal form of f~ and G~);
* with F = 0 the energy is constant along a simulation of (3).

Every test is derandomized and uses no example database, so a run in CI
checks the same chains as a run here.
"""

import json
import math

import numpy as np
import pytest
import sympy
from hypothesis import HealthCheck, event, given, note, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from eectl.analysis.linearization import linearize, passive_choices
from eectl.errors import RobotFileError
from eectl.model.dynamics import derive
from eectl.model.numeric import lambdify
from eectl.model.robot import Robot, load_robot
from eectl.model.trigform import is_zero

# derandomize: the same examples on every run (CI is reproducible);
# database=None: no .hypothesis/ folder, nothing replayed from earlier runs.
# function_scoped_fixture: conftest's autouse fixture gives each test a private
# cache folder; these tests never touch the cache, so sharing it between the
# examples of one test is harmless.
PROPERTY = settings(
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture],
)

MASS, LENGTH, INERTIA = (0.2, 3.0), (0.2, 2.0), (0.01, 1.0)


# --- Robot files as TOML text ------------------------------------------------


def _toml_value(value) -> str:
    """A Python value as an inline TOML value (tables inline, on one line)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value)  # JSON string escapes are TOML basic-string escapes
    if isinstance(value, list):
        return "[" + ", ".join(_toml_value(x) for x in value) + "]"
    if isinstance(value, dict):
        return "{ " + ", ".join(f"{_toml_key(k)} = {_toml_value(v)}" for k, v in value.items()) + " }"
    raise TypeError(value)


def _toml_key(key: str) -> str:
    bare = key and all(c.isascii() and (c.isalnum() or c in "_-") for c in key)
    return key if bare else json.dumps(key)


def to_toml(doc: dict) -> str:
    """A robot document as TOML: scalars first, then [tables] and [[arrays of tables]]."""
    lines, tables = [], []
    for key, value in doc.items():
        is_table = isinstance(value, dict)
        is_array_of_tables = isinstance(value, list) and value and all(isinstance(x, dict) for x in value)
        if is_table or is_array_of_tables:
            tables.append((key, value))
        else:
            lines.append(f"{_toml_key(key)} = {_toml_value(value)}")
    for key, value in tables:
        for table in [value] if isinstance(value, dict) else value:
            lines.append("")
            lines.append(f"[{_toml_key(key)}]" if isinstance(value, dict) else f"[[{_toml_key(key)}]]")
            lines.extend(f"{_toml_key(k)} = {_toml_value(v)}" for k, v in table.items())
    return "\n".join(lines) + "\n"


def _number(lo, hi, precise):
    """Floats in [lo, hi]: any double, or two decimals (small exact rationals)."""
    if precise:
        # No values below 1e-6 but 0 itself: an expression string refuses a literal such
        # as "1.8e-292" (more digits than its bound), and no link is that small.
        return st.floats(max(lo, 1e-6), hi) | (st.just(0.0) if lo == 0 else st.nothing())
    return st.integers(round(lo * 100), round(hi * 100)).map(lambda k: k / 100)


@st.composite
def chains(draw, min_joints=3, max_joints=5, precise=True):
    """A valid planar chain: (TOML document, the values it stands for).

    The values are ``{"plane", "joints": [(type, mass, length, com, inertia)]}``.
    Each numeric field is written as a TOML number, as an expression string
    holding the number, as a parameter name, or as an expression in parameters.
    """
    n = draw(st.integers(min_joints, max_joints))
    parameters = {}

    def field(value, name):
        how = draw(st.sampled_from(["number", "string", "parameter", "expression"]))
        if how == "number":
            return value
        if how == "string":
            return repr(value)
        if how == "parameter":
            parameters[name] = value
            return name
        parameters[name] = 2 * value  # exact in binary: the file still stands for `value`
        return f"{name}/2"

    plane = draw(st.sampled_from(["horizontal", "vertical"]))
    doc = {"name": "random_chain", "plane": plane}
    if draw(st.booleans()):
        doc["gravity"] = draw(_number(1.0, 20.0, precise))
    if draw(st.booleans()):
        doc["base"] = [draw(_number(-2.0, 2.0, precise)), draw(_number(-2.0, 2.0, precise))]
    doc["parameters"] = parameters
    joints, values = [], []
    for i in range(1, n + 1):
        type_ = draw(st.sampled_from(["prismatic", "revolute"]))
        k = draw(st.integers(-4, 4))
        axis = draw(
            st.sampled_from([k * math.pi / 4, f"{k}*pi/4"])
            | st.floats(-math.pi, math.pi, allow_nan=False).map(lambda x: x if precise else round(x, 2))
        )
        mass = draw(_number(*MASS, precise))
        length = draw(_number(*LENGTH, precise))
        fraction = draw(_number(0.0, 1.0, precise))
        com = min(fraction * length, length)
        inertia = draw(_number(*INERTIA, precise))
        link = {"mass": field(mass, f"m{i}"), "length": field(length, f"l{i}")}
        if isinstance(link["length"], str) and link["length"] == f"l{i}" and draw(st.booleans()):
            link["com"], com = f"{fraction!r}*l{i}", fraction * length  # com given as a fraction of l_i
        else:
            link["com"] = field(com, f"c{i}")
        link["inertia"] = field(inertia, f"j{i}")
        joint = {"name": f"q{i}", "type": type_}
        if axis != 0 or draw(st.booleans()):
            joint["axis"] = axis
        joint["link"] = link
        joints.append(joint)
        values.append((type_, mass, length, com, inertia, _axis_value(axis)))
    doc["joints"] = joints
    if not parameters:
        del doc["parameters"]
    return doc, {"plane": plane, "joints": values}


def _axis_value(axis) -> float:
    if isinstance(axis, str):
        return int(axis.split("*")[0]) * math.pi / 4
    return axis


def write(tmp_path_factory, text) -> str:
    path = tmp_path_factory.mktemp("chain") / "robot.toml"
    path.write_bytes(text if isinstance(text, bytes) else text.encode())
    return path


def _derive(tmp_path_factory, doc):
    return derive(load_robot(write(tmp_path_factory, to_toml(doc))))


def _derived(tmp_path_factory, doc):
    """``_derive`` inside a Hypothesis test: the file is shown on failure, its shape counted."""
    note(to_toml(doc))
    kinds = "".join(j["type"][0].upper() for j in doc["joints"])
    event(f"{len(kinds)} joints")
    event(f"{doc['plane']} {kinds}")
    return _derive(tmp_path_factory, doc)


# --- 1. Loading never crashes -------------------------------------------------


@settings(PROPERTY, max_examples=60)
@given(chain=chains())
def test_valid_chains_load_with_the_values_written(tmp_path_factory, chain):
    doc, values = chain
    text = to_toml(doc)
    note(text)
    robot = load_robot(write(tmp_path_factory, text))
    assert isinstance(robot, Robot)
    assert robot.coordinates == tuple(f"q{i}" for i in range(1, len(doc["joints"]) + 1))
    assert robot.plane == values["plane"]
    subs = robot.parameter_values
    for joint, (type_, mass, length, com, inertia, axis) in zip(robot.joints, values["joints"]):
        assert joint.type == type_
        link = joint.link
        written = [link.mass, link.length, link.com, link.inertia, joint.axis]
        for expr, value in zip(written, [mass, length, com, inertia, axis]):
            assert float(expr.xreplace(subs)) == pytest.approx(value, rel=1e-12, abs=1e-15)


# Values that a broken file may hold where a number, a string or a table belongs.
_HOSTILE = [
    "__import__('os').system('true')",
    "().__class__",
    "lambda: 0",
    "[x for x in ()]",
    "foo",
    "q1",
    "m1 +",
    "sqrt(-1)",
    "1/0",
    "10**10**10",
    "((((((((((1))))))))))" * 3,
    "exp(1000000)",
    "pi",
    "tan(pi/2)",
    "",
    " ",
    "1e400",
    "0",
    "-1",
    "nan",
    "inf",
]
_JUNK = st.recursive(
    st.none()
    | st.booleans()
    | st.integers(-(2**70), 2**70)
    | st.floats()
    | st.sampled_from(_HOSTILE)
    | st.text(max_size=8),
    lambda inner: st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=5), inner, max_size=3),
    max_leaves=6,
)


def _paths(value, prefix=()):
    """Every path (tuple of keys and indices) into a nested document."""
    yield prefix
    if isinstance(value, dict):
        for k, v in value.items():
            yield from _paths(v, prefix + (k,))
    elif isinstance(value, list):
        for i, v in enumerate(value):
            yield from _paths(v, prefix + (i,))


def _drop_none(value):
    """TOML has no null: a None stands for a key that is left out."""
    if isinstance(value, dict):
        return {k: _drop_none(v) for k, v in value.items() if v is not None}
    if isinstance(value, list):
        return [_drop_none(v) for v in value if v is not None]
    return value


@st.composite
def broken_files(draw):
    """A valid 3-joint chain with one to three edits, as TOML text (or bytes)."""
    doc, _ = draw(chains(3, 3))
    for _ in range(draw(st.integers(1, 3))):
        paths = [p for p in _paths(doc) if p]
        path = draw(st.sampled_from(paths))
        parent = doc
        for key in path[:-1]:
            parent = parent[key]
        edit = draw(st.sampled_from(["replace", "delete", "add"]))
        if edit == "replace":
            parent[path[-1]] = draw(_JUNK)
        elif edit == "delete":
            del parent[path[-1]]
        elif isinstance(parent, dict):
            parent[draw(st.text(min_size=1, max_size=6))] = draw(_JUNK)
        else:
            parent.append(draw(_JUNK))
    text = to_toml(_drop_none(doc))
    how = draw(st.sampled_from(["as is", "as is", "as is", "truncated", "garbage"]))
    if how == "truncated":
        return text[: draw(st.integers(0, len(text)))]
    if how == "garbage":
        at = draw(st.integers(0, len(text)))
        return text[:at].encode() + draw(st.binary(min_size=1, max_size=8)) + text[at:].encode()
    return text


@settings(PROPERTY, max_examples=300)
@given(text=broken_files())
def test_loading_never_crashes(tmp_path_factory, text):
    note(repr(text))
    try:
        robot = load_robot(write(tmp_path_factory, text))
    except RobotFileError as exc:
        event(f"refused: {exc.key.split('[')[0] or '(file)'}")
        assert str(exc).count("\n") == 0  # one line that names the file and the key
    else:
        event("loaded")
        assert isinstance(robot, Robot)


# --- 2. B(q) symmetric positive definite ----------------------------------------


@settings(PROPERTY, max_examples=12)
@given(chain=chains(), seed=st.integers(0, 2**32 - 1))
def test_inertia_is_symmetric_positive_definite(tmp_path_factory, chain, seed):
    dyn = _derived(tmp_path_factory, chain[0])
    assert dyn.B == dyn.B.T  # exactly, entry by entry
    B = lambdify([dyn.B], dyn.q)
    rng = np.random.default_rng(seed)
    for q in rng.uniform(-3, 3, (20, dyn.n)):
        (Bq,) = B(*q)
        assert np.array_equal(Bq, Bq.T)
        eigenvalues = np.linalg.eigvalsh(Bq)
        assert eigenvalues.min() > 1e-9 * eigenvalues.max(), (q, eigenvalues)


def _spec_kinematics(values, base, q):
    """Link angles, centres of mass and tip of a chain, straight from robot-format.md."""
    theta, joint = 0.0, np.array(base, dtype=float)
    angles, coms = [], []
    for (type_, _, length, com, _, axis), qi in zip(values["joints"], q):
        if type_ == "revolute":
            theta, origin = theta + qi + axis, joint
        else:
            origin = joint + qi * np.array([math.cos(theta + axis), math.sin(theta + axis)])
        direction = np.array([math.cos(theta), math.sin(theta)])
        angles.append(theta)
        coms.append(origin + com * direction)
        joint = origin + length * direction
    return np.array(angles), np.array(coms), joint


@settings(PROPERTY, max_examples=8)
@given(chain=chains(), seed=st.integers(0, 2**32 - 1))
def test_inertia_and_tip_follow_the_spec_kinematics(tmp_path_factory, chain, seed):
    """B = sum m_i Jv_i^T Jv_i + I_i Jw_i^T Jw_i and p(q), with Jacobians by central differences."""
    doc, values = chain
    dyn = _derived(tmp_path_factory, doc)
    base = doc.get("base", [0.0, 0.0])
    B_p = lambdify([dyn.B, dyn.p], dyn.q)
    rng = np.random.default_rng(seed)
    h = 1e-6
    for q in rng.uniform(-2, 2, (5, dyn.n)):
        steps = [
            (_spec_kinematics(values, base, q + h * e), _spec_kinematics(values, base, q - h * e))
            for e in np.eye(dyn.n)
        ]
        Jw = np.array([(plus[0] - minus[0]) / (2 * h) for plus, minus in steps]).T  # (links, n)
        Jv = np.array([(plus[1] - minus[1]) / (2 * h) for plus, minus in steps])  # (n, links, 2)
        expected = sum(
            mass * Jv[:, i, :] @ Jv[:, i, :].T + inertia * np.outer(Jw[i], Jw[i])
            for i, (_, mass, _, _, inertia, _) in enumerate(values["joints"])
        )
        Bq, pq = B_p(*q)
        assert np.allclose(Bq, expected, rtol=1e-7, atol=1e-7)
        assert np.allclose(pq.ravel(), _spec_kinematics(values, base, q)[2], rtol=1e-12, atol=1e-12)


# --- 3. dB/dt - 2C skew-symmetric ------------------------------------------------


@settings(PROPERTY, max_examples=12)
@given(chain=chains())
def test_Bdot_minus_2C_is_skew_symmetric(tmp_path_factory, chain):
    """Exact: a 5-joint chain takes at most about a second with ``is_zero``."""
    dyn = _derived(tmp_path_factory, chain[0])
    C = dyn.christoffel_matrix()
    Bdot = sum((dyn.B.diff(qi) * dqi for qi, dqi in zip(dyn.q, dyn.dq)), sympy.zeros(dyn.n, dyn.n))
    N = Bdot - 2 * C
    assert all(is_zero(x) for x in N + N.T)
    assert all(is_zero(x) for x in C * sympy.Matrix(dyn.dq) - dyn.c)


# --- 4. The feedback (7) gives q_a'' = u on the full model --------------------------

# |det| of the matrix of (5) over the product of its column norms (Hadamard's
# bound): below this the rank condition is numerically singular and F is skipped.
SINGULAR = 1e-6


@settings(PROPERTY, max_examples=6)
@given(chain=chains(3, 3, precise=False), seed=st.integers(0, 2**32 - 1))
def test_feedback_7_gives_qdd_a_equal_u(tmp_path_factory, chain, seed):
    """Every choice of q_b; q'' of (3) under F of (7) has q_a'' = u and q_b'' = f~ + G~ u (9)."""
    dyn = _derived(tmp_path_factory, chain[0])
    model = lambdify([dyn.B, dyn.c + dyn.e, dyn.J], dyn.q + dyn.dq)
    rng = np.random.default_rng(seed)
    checked = 0
    for passive in passive_choices(dyn.n, dyn.m):
        lin = linearize(dyn, passive)
        if not lin.admissible:
            event("a choice of q_b that is never admissible")
            continue
        feedback = lambdify([lin.F, lin.f_tilde, lin.G_tilde], dyn.q + dyn.dq + lin.u)
        for _ in range(5):
            q, dq, u = rng.uniform(-2, 2, dyn.n), rng.uniform(-1, 1, dyn.n), rng.uniform(-1, 1, dyn.m)
            B, h, J = model(*q, *dq)
            rank_matrix = np.hstack([J.T, B[:, list(passive)]])  # (5), up to the order of rows
            hadamard = np.prod(np.linalg.norm(rank_matrix, axis=0))
            if abs(np.linalg.det(rank_matrix)) < SINGULAR * hadamard:
                event("a numerically singular state skipped")
                continue
            F, f_tilde, G_tilde = feedback(*q, *dq, *u)
            qdd = np.linalg.solve(B, J.T @ F.ravel() - h.ravel())
            scale = 1 + np.abs(F).max()
            assert np.allclose(qdd[list(lin.active)], u, rtol=0, atol=1e-9 * scale), (passive, q, dq, u)
            assert np.allclose(qdd[list(lin.passive)], f_tilde.ravel() + G_tilde @ u, rtol=0, atol=1e-9 * scale)
            checked += 1
    event(f"states checked: {checked}")


# --- 5. Energy is conserved with F = 0 ---------------------------------------------


@settings(PROPERTY, max_examples=8)
@given(chain=chains(), seed=st.integers(0, 2**32 - 1))
def test_energy_is_conserved_with_zero_force(tmp_path_factory, chain, seed):
    """E = q'^T B q' / 2 + U(q) is constant along (3) with F = 0 (2 s, rtol 1e-10)."""
    dyn = _derived(tmp_path_factory, chain[0])
    n = dyn.n
    B_U = lambdify([dyn.B, dyn.potential], dyn.q)
    h = lambdify([dyn.c + dyn.e], dyn.q + dyn.dq)

    def rhs(t, x):
        Bq, _ = B_U(*x[:n])
        (hq,) = h(*x)
        return np.concatenate([x[n:], np.linalg.solve(Bq, -hq.ravel())])

    def energies(x):
        Bq, U = B_U(*x[:n])
        return 0.5 * x[n:] @ Bq @ x[n:], float(U)

    rng = np.random.default_rng(seed)
    x0 = np.concatenate([rng.uniform(-2, 2, n), rng.uniform(-1, 1, n)])
    sol = solve_ivp(rhs, (0, 2), x0, rtol=1e-10, atol=1e-12, dense_output=True)
    assert sol.success, sol.message
    kinetic, potential = np.array([energies(sol.sol(t)) for t in np.linspace(0, 2, 21)]).T
    total = kinetic + potential
    scale = kinetic.max() + np.ptp(potential) + 1e-12  # the energy that changes form
    assert np.ptp(total) < 1e-7 * scale, (np.ptp(total), scale)


# --- Reserved names (a clash found while writing these tests) ---------------------------


def _rrr(names):
    joints = [
        {"name": name, "type": "revolute", "link": {"mass": 1.0, "length": 1.0, "com": 0.5, "inertia": 0.1}}
        for name in names
    ]
    return {"name": "rrr", "joints": joints}


def test_a_coordinate_named_like_an_input_is_refused(tmp_path_factory):
    """u1 would be the same sympy Symbol as the input u1 of (8) (and a column of trajectory.csv):
    the name is reserved, and the file is refused naming the key."""
    path = tmp_path_factory.mktemp("reserved") / "robot.toml"
    path.write_text(to_toml(_rrr(["u1", "q2", "q3"])))
    with pytest.raises(RobotFileError, match=r"joints\[1\]\.name.*reserved"):
        load_robot(path)
