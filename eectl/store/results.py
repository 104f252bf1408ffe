"""Typed, immutable results of the pipeline: the one place that knows the JSON layout (issue 11).

``Analysis.from_document(doc)`` reads an ``analysis.json`` document, ``SteerResult.from_document``
a ``steer.json`` with its ``trajectory.csv`` (and `study_results` the studies' ``robustness.json``
and ``sweep.json``), without sympy or numpy (a cache hit stays fast);
``to_document()`` gives the document back unchanged.  Every consumer -- the text summaries,
steer's choice of partitions, the figures, the report, the reproduction -- reads these.
A notebook shows each of them as a table (``_repr_html_``).

Examples
--------
>>> a = eectl.analyze("robots/ppr.toml", grid=21)
>>> [p.passive for p in a.admissible]
[('q1',), ('q2',), ('q3',)]
>>> q3 = a.partition("q3")
>>> q3.form, q3.brockett_holds
('general', False)
>>> a.partition("q2").G_tilde
(('5*tan(q3)/3', '-2/(9*cos(q3))'),)
>>> Analysis.from_document(a.to_document()) == a
True
"""

from __future__ import annotations

import html
from dataclasses import dataclass, field
from types import MappingProxyType

from eectl.store.frozen import frozen, thawed


@dataclass(frozen=True)
class Accessibility:
    """The accessibility rank condition at rest over a fixed grid (`eectl.analysis.accessibility`)."""

    verdict: str  # "accessible", "accessible off a thin set", "not accessible" or "undecided"
    generic_rank: int
    state_dimension: int
    fraction_full_rank: float
    points: int
    reason: str | None = None  # how it was decided, where not on the grid of rest points

    @classmethod
    def from_document(cls, d) -> Accessibility | None:
        if d is None:
            return None
        return cls(
            d["verdict"], d["generic_rank"], d["state_dimension"], d["fraction_full_rank"], d["points"], d.get("reason")
        )


@dataclass(frozen=True)
class Pair:
    """Condition (26) for one pair (j, k) of inputs, decided from the structure of psi (Sect. 4)."""

    j: int
    k: int
    verdict: str
    exceptional_set: str | None
    fraction_holds: float


@dataclass(frozen=True)
class ControllabilityTest:
    """Condition (26) (``stlc``) or its input-change version (``stlc_input_change``), Sect. 4."""

    available: bool
    verdict: str  # "holds", "holds generically", "holds on part" or "inconclusive"
    exceptional_set: str | None  # the equation off which it holds ("holds generically")
    reason: str  # why: the verdict's reason, or why the test is not available
    condition: str | None
    j: int | None
    k: int | None
    fraction_holds: float | None  # of the grid's points
    fraction_singular: float | None
    grid_coordinates: tuple[str, ...]  # the coordinates the grid spans
    grid_points: int | None
    equilibria: str | None  # the set of equilibria the test covers
    accessibility: Accessibility | None
    accessibility_ranks: tuple[int, ...]  # at sample equilibria
    T: tuple[tuple[float, ...], ...] | None  # the input change u = T v at sample_q (input change only)
    sample_q: tuple[float, ...] | None
    pairs: tuple[Pair, ...]  # every pair (j, k) tried, n - m = 1

    def pair(self, j: int, k: int) -> Pair:
        return next(p for p in self.pairs if (p.j, p.k) == (j, k))

    @classmethod
    def from_document(cls, d) -> ControllabilityTest:
        grid = d.get("grid") or {}
        return cls(
            available=d["available"],
            verdict=d["verdict"],
            exceptional_set=d.get("exceptional_set"),
            reason=d.get("verdict_reason") or d.get("explanation", ""),
            condition=d.get("condition"),
            j=d.get("j"),
            k=d.get("k"),
            fraction_holds=d.get("fraction_holds"),
            fraction_singular=d.get("fraction_singular"),
            grid_coordinates=tuple(grid.get("coordinates", ())),
            grid_points=grid.get("points"),
            equilibria=d.get("equilibria"),
            accessibility=Accessibility.from_document(d.get("accessibility")),
            accessibility_ranks=tuple(r["rank"] for r in d.get("accessibility_rank", ())),
            T=tuple(tuple(row) for row in d["T"]) if d.get("T") else None,
            sample_q=tuple(d["sample_q"]) if d.get("sample_q") else None,
            pairs=tuple(
                Pair(p["j"], p["k"], p["verdict"], p["exceptional_set"], p["fraction_holds"])
                for p in d.get("pairs", ())
            ),
        )

    @property
    def summary(self) -> str:
        """The verdict, with its exceptional set where there is one."""
        if not self.available:
            return "not available"
        return self.verdict + (f" (except where {self.exceptional_set})" if self.exceptional_set else "")


@dataclass(frozen=True)
class RankCondition:
    """Where the rank condition (5) fails: det of the q_a rows of the feedback (7)."""

    determinant: str
    equation: str | None  # None: det (5) never vanishes
    everywhere: bool  # det (5) vanishes identically: the partition is not admissible
    solutions: MappingProxyType  # coordinate -> its values in range where det (5) = 0 (one-angle sets)

    @classmethod
    def from_document(cls, d) -> RankCondition:
        return cls(
            d["determinant"]["str"],
            d["equation"],
            d["everywhere"],
            MappingProxyType({q: tuple(v) for q, v in d["solutions"].items()}),
        )


@dataclass(frozen=True)
class Reason:
    """One condition of Sect. 3 behind a form, by its id (``"assumption1"``, ``"case1.15"``, ...),
    and whether it holds for a partition."""

    id: str
    statement: str
    holds: bool


@dataclass(frozen=True)
class ParameterCondition:
    """Parameter values where one decision of a partition differs from the file's (issue 36):
    ``equation`` (``"<sympy str> = 0"``, several joined by `` and ``) in the parameters' names,
    ``effect`` in words, ``holds_at_file`` when the file lies on it (leaving it is the change)."""

    decision: str  # "admissible", a reason's id ("prop1.13"), "equilibria", "psi_22"
    statement: str
    equation: str
    effect: str
    holds_at_file: bool
    method: str
    excluded_factors: tuple[str, ...]

    @classmethod
    def from_document(cls, d) -> ParameterCondition:
        return cls(
            d["decision"],
            d["statement"],
            d["equation"],
            d["effect"],
            d["holds_at_file"],
            d["method"],
            tuple(d.get("excluded_factors", ())),
        )


@dataclass(frozen=True)
class PartitionResult:
    """One choice of passive coordinates q_b: the rank condition (5), the form (Sect. 3), the
    controllability tests (Sect. 4) and Brockett's condition (Prop. 4)."""

    passive: tuple[str, ...]
    active: tuple[str, ...]
    admissible: bool
    note: str | None  # why not admissible
    rank_condition: RankCondition
    assumption1: bool | None
    assumption1_detail: str | None
    form: str | None  # "caplygin", "triangular" or "general"; None when not admissible
    form_summary: str | None
    reasons: tuple[Reason, ...]  # the conditions behind the form
    f_tilde: tuple[str, ...]
    G_tilde: tuple[tuple[str, ...], ...]
    psi: MappingProxyType | None  # "j,k" -> psi_jk of (26), n - m = 1
    stlc: ControllabilityTest | None
    stlc_input_change: ControllabilityTest | None
    brockett_holds: bool | None
    brockett: str | None
    parameter_conditions: tuple[ParameterCondition, ...] | None  # None unless asked for (--conditions)
    document: MappingProxyType = field(repr=False, compare=False)

    def reason(self, rid: str) -> Reason:
        return next(r for r in self.reasons if r.id == rid)

    @property
    def singular_set(self) -> str | None:
        """The equation where (5) fails (None: never)."""
        return self.rank_condition.equation

    @classmethod
    def from_document(cls, d) -> PartitionResult:
        ok = d["admissible"]
        return cls(
            passive=tuple(d["passive"]),
            active=tuple(d["active"]),
            admissible=ok,
            note=d.get("note"),
            rank_condition=RankCondition.from_document(d["rank_condition"]),
            assumption1=d.get("assumption1"),
            assumption1_detail=d.get("assumption1_detail"),
            form=d.get("form"),
            form_summary=d.get("form_summary"),
            reasons=tuple(Reason(r["id"], r["statement"], r["holds"]) for r in d.get("reasons", ())),
            f_tilde=tuple(x[0] if isinstance(x, list) else x for x in d.get("f_tilde", ())),
            G_tilde=tuple(tuple(row) for row in d.get("G_tilde", ())),
            psi=MappingProxyType(dict(d["psi"])) if d.get("psi") is not None else None,
            stlc=ControllabilityTest.from_document(d["stlc"]) if ok else None,
            stlc_input_change=ControllabilityTest.from_document(d["stlc_input_change"]) if ok else None,
            brockett_holds=d["brockett"]["necessary_condition_holds"] if ok else None,
            brockett=d["brockett"]["verdict"] if ok else None,
            parameter_conditions=tuple(ParameterCondition.from_document(c) for c in d["parameter_conditions"])
            if "parameter_conditions" in d
            else None,
            document=frozen(d),
        )


@dataclass(frozen=True)
class Analysis:
    """The result of `eectl analyze` for one robot file."""

    robot: str
    title: str
    n: int
    m: int
    inputs: tuple[str, ...]  # the names of the inputs u of B q'' + c + e = J^T u
    coordinates: tuple[str, ...]
    plane: str
    B: tuple[tuple[str, ...], ...]  # the entries of (3), as sympy prints them
    c: tuple[str, ...]
    e: tuple[str, ...]
    J: tuple[tuple[str, ...], ...]
    grid: int  # the options it was computed with
    symbolic: bool
    partitions: tuple[PartitionResult, ...]
    document: MappingProxyType = field(repr=False, compare=False)

    @classmethod
    def from_document(cls, doc: dict) -> Analysis:
        """From an ``analysis.json`` document (no sympy, no numpy)."""
        matrix = lambda key: tuple(tuple(row) for row in doc[key]["str"])  # noqa: E731
        return cls(
            robot=doc["robot"],
            title=doc["title"],
            n=doc["n"],
            m=doc["m"],
            inputs=tuple(doc["inputs"]),
            coordinates=tuple(doc["coordinates"]),
            plane=doc["plane"],
            B=matrix("B"),
            c=tuple(row[0] for row in doc["c"]["str"]),
            e=tuple(row[0] for row in doc["e"]["str"]),
            J=matrix("J"),
            grid=doc["options"]["grid"],
            symbolic=doc["options"]["symbolic"],
            partitions=tuple(PartitionResult.from_document(p) for p in doc["partitions"]),
            document=frozen(doc),
        )

    @property
    def admissible(self) -> tuple[PartitionResult, ...]:
        """The partitions where (5) holds somewhere: those the feedback (7) exists for."""
        return tuple(p for p in self.partitions if p.admissible)

    def to_document(self) -> dict:
        """The ``analysis.json`` document this was read from, as plain dicts and lists."""
        return thawed(self.document)

    def partition(self, *passive: str) -> PartitionResult:
        """The partition with these passive coordinates: ``a.partition("q2")``."""
        wanted = tuple(passive[0].replace(" ", "").split(",")) if len(passive) == 1 else tuple(passive)
        for p in self.partitions:
            if set(p.passive) == set(wanted):
                return p
        choices = ", ".join("(" + ", ".join(p.passive) + ")" for p in self.partitions)
        raise KeyError(f"no partition with q_b = ({', '.join(wanted)}); the analysis has {choices}")

    def _repr_html_(self) -> str:
        rows = []
        for p in self.partitions:
            cells = [", ".join(p.passive), p.form or "not admissible", p.singular_set or "never"]
            if p.admissible:
                cells += [p.stlc.summary, p.stlc_input_change.summary]
                cells.append("holds" if p.brockett_holds else "fails")
            rows.append("<tr>" + "".join(f"<td>{html.escape(str(c))}</td>" for c in cells) + "</tr>")
        head = "".join(
            f"<th>{h}</th>" for h in ("q_b", "form", "(5) fails where", "(26)", "(26) after u = T v", "Brockett")
        )
        return (
            f"<p><b>{html.escape(self.robot)}</b>: {html.escape(self.title)} (n = {self.n}, m = {self.m}, "
            f"{html.escape(self.plane)} plane)</p><table><tr>{head}</tr>{''.join(rows)}</table>"
        )


def phase1_bounds(doc) -> list[float]:
    """The bounds on |u_i| phase 1 of a steer.json document used: its gains, or less where the
    planner chose a slower move (near the singular set; the general form)."""
    moves = [x["u"] for x in doc["segments"] if x["phase"] == 1]
    if not moves:
        return list(doc["options"]["phase1_gain"])
    return [max(abs(u[i]) for u in moves) for i in range(len(moves[0]))]


def cycle_delta(duration: float, skew: float = 1.0) -> float:
    """delta of a cycle of phase 2 lasting ``duration``: a rectangle lasts 4 delta, a skewed cycle
    (3 + skew) delta (`steering.cycle.cycle_duration`)."""
    return duration / (3.0 + skew)


@dataclass(frozen=True)
class Segment:
    """A piece of constant auxiliary input u of (8) (in the order of the active coordinates), from
    the planner or from steer.json alike; ``phase`` 1 or 2 of Sect. 5.

    ``passive`` names the partition whose feedback (7) drives it when a plan switches partitions
    (`steering.switching.switching_plan`); None: the plan's one partition."""

    t0: float
    t1: float
    u: tuple[float, ...]
    phase: int
    passive: tuple[str, ...] | None = None


@dataclass(frozen=True)
class Cycle:
    """One cycle of phase 2 (Sect. 5), from the planner or from steer.json: amplitudes U, and its
    effect on q_b and q_b'."""

    t0: float
    duration: float
    U: tuple[float, ...]
    position_change: float
    velocity_change: float
    skew: float = 1.0  # below 1: q_a2 starts skew * delta after q_a1, cutting two corners (a skewed cycle)

    @property
    def delta(self) -> float:
        """delta of the cycle's pieces (`cycle_delta`)."""
        return cycle_delta(self.duration, self.skew)

    @property
    def sides(self) -> tuple[float, ...]:
        """The side lengths U_i (delta/2)^2 of the rectangle in the q_a plane (Fig. 3), by active coordinate."""
        return tuple(u * self.delta**2 / 4 for u in self.U)


@dataclass(frozen=True)
class VelocityCurve:
    """Fig. 4: the change of q_b' after one cycle against U2, at the first cycle's U1 (None: a cycle
    that passes near the singular set)."""

    U1: float
    U2: tuple[float, ...]
    velocity_change: tuple[float | None, ...]
    U2_star: float
    omitted: str


@dataclass(frozen=True)
class ReplanStep:
    """One stretch of a re-planned run: when it ended (``t``, s), after what (``"phase 1"``,
    ``"cycle"``, ...), the distance to the goal then and the largest measured |q_i - q_d,i|, |q_i'|."""

    t: float
    after: str
    error: float
    largest_measured: float


@dataclass(frozen=True)
class Replanning:
    """``execution.replan`` of steer.json: re-planning from the measured state until ``tolerance``
    or ``max_cycles`` cycles; whether it was ``reached``, why it ``stopped`` (None: reached), each
    stretch, and the open-loop plan's error on the same plant."""

    tolerance: float
    max_cycles: int
    reached: bool
    stopped: str | None
    history: tuple[ReplanStep, ...]
    open_loop_error: float


@dataclass(frozen=True)
class ExecutionResult:
    """``execution`` of steer.json: the verified plan run on a plant (``plant``: its ``robot`` name
    and ``content_hash``; None: the model), with measurement ``noise`` (seeded by ``seed``),
    ``sampled`` or continuous F, re-planned or not; where it ended and how far from the goal."""

    plant: MappingProxyType | None
    noise: float
    seed: int
    sampled: bool
    replan: Replanning | None
    final_q: tuple[float, ...]
    final_qd: tuple[float, ...]
    final_error: float
    max_force: float

    @classmethod
    def from_document(cls, d: dict) -> ExecutionResult:
        r = d.get("replan")
        replan = None
        if r is not None:
            history = tuple(ReplanStep(h["t"], h["after"], h["error"], h["largest_measured"]) for h in r["history"])
            replan = Replanning(
                r["tolerance"], r["max_cycles"], r["reached"], r["stopped"], history, r["open_loop_error"]
            )
        return cls(
            plant=None if d["plant"] is None else frozen(d["plant"]),
            noise=d["noise"],
            seed=d["seed"],
            sampled=d["sampled"],
            replan=replan,
            final_q=tuple(d["final_state"]["q"]),
            final_qd=tuple(d["final_state"]["qd"]),
            final_error=d["final_error"],
            max_force=d["max_force"],
        )


@dataclass(frozen=True)
class SteerResult:
    """The result of `eectl steer`: the plan, its verification on the full model (3) and the
    sampled trajectory (``trajectory.csv``)."""

    robot: str
    coordinates: tuple[str, ...]
    inputs: tuple[str, ...]  # trajectory.csv's input columns
    active: tuple[str, ...]
    passive: tuple[str, ...]
    form: str
    choice_reason: str  # why this partition
    options: MappingProxyType  # as resolved (start, goal, bounds, cycle time, dt)
    start_q: tuple[float, ...]
    start_qd: tuple[float, ...]
    goal_q: tuple[float, ...]
    phase1_time: float
    total_time: float
    after_phase1_q: tuple[float, ...]
    segments: tuple[Segment, ...]  # the plan's, in time order
    cycles: tuple[Cycle, ...]
    velocity_curve: VelocityCurve | None
    final_q: tuple[float, ...]  # reached on the full model (3)
    final_qd: tuple[float, ...]
    final_error: float
    max_force: float
    #: The search's spending, as scipy's OptimizeResult reports nfev: ``status`` ("reached"), the
    #: ``model_evaluations`` spent planning (`steering.budget.Budget`'s units) and the budgets
    #: ``allowed`` (shooting, crossing, and the automatic choice's when eectl chose)
    effort: MappingProxyType
    trajectory_csv: str = field(repr=False)
    timing: MappingProxyType | None = field(default=None, compare=False)  # seconds, not in steer.json
    #: The run on a plant, with noise or sampled (``--plant``, ``--noise``, ``--hold``); trajectory.csv
    #: is then that run.  None otherwise.
    execution: ExecutionResult | None = None
    document: MappingProxyType = field(default=None, repr=False, compare=False)

    @classmethod
    def from_document(cls, doc: dict, trajectory_csv: str, timing=None) -> SteerResult:
        """From a ``steer.json`` document and its ``trajectory.csv`` (no sympy, no numpy)."""
        return cls(
            robot=doc["robot"],
            coordinates=tuple(doc["coordinates"]),
            inputs=tuple(doc["inputs"]),
            active=tuple(doc["active"]),
            passive=tuple(doc["passive"]),
            form=doc["form"],
            choice_reason=doc["partition_choice"]["reason"],
            options=frozen(doc["options"]),
            start_q=tuple(doc["start"]["q"]),
            start_qd=tuple(doc["start"]["qd"]),
            goal_q=tuple(doc["goal"]["q"]),
            phase1_time=doc["phase1_time"],
            total_time=doc["total_time"],
            after_phase1_q=tuple(doc["after_phase1"]["q"]),
            segments=tuple(
                Segment(s["t0"], s["t1"], tuple(s["u"]), s["phase"], tuple(s["passive"]) if "passive" in s else None)
                for s in doc["segments"]
            ),
            cycles=tuple(
                Cycle(
                    c["t0"],
                    c["duration"],
                    tuple(c["U"]),
                    c["position_change"],
                    c["velocity_change"],
                    c.get("skew", 1.0),
                )
                for c in doc["cycles"]
            ),
            velocity_curve=None
            if (v := doc["velocity_change_curve"]) is None
            else VelocityCurve(v["U1"], tuple(v["U2"]), tuple(v["velocity_change"]), v["U2_star"], v["omitted"]),
            final_q=tuple(doc["final_state"]["q"]),
            final_qd=tuple(doc["final_state"]["qd"]),
            final_error=doc["final_error"],
            max_force=doc["max_force"],
            effort=frozen(doc["effort"]),
            trajectory_csv=trajectory_csv,
            timing=None if timing is None else MappingProxyType(dict(timing)),
            execution=None if "execution" not in doc else ExecutionResult.from_document(doc["execution"]),
            document=frozen(doc),
        )

    def to_document(self) -> dict:
        """The ``steer.json`` document, as plain dicts and lists."""
        return thawed(self.document)

    def trajectory(self) -> dict:
        """``trajectory.csv`` as numpy arrays by column name (t, q, dq names, u1.., the inputs)."""
        # numpy: for the trajectory only, not on a cache hit
        import numpy as np

        lines = self.trajectory_csv.strip().splitlines()
        table = np.array([[float(x) for x in line.split(",")] for line in lines[1:]])
        return {name: table[:, i] for i, name in enumerate(lines[0].split(","))}

    def _repr_html_(self) -> str:
        q = lambda v: "(" + ", ".join(f"{x:.6g}" for x in v) + ")"  # noqa: E731
        rows = [
            ("q_b", ", ".join(self.passive)),
            ("form", self.form),
            ("phase 1", f"{self.phase1_time:.6g} s"),
            ("cycles", str(len(self.cycles))),
            ("total time", f"{self.total_time:.6g} s"),
            ("reached (full model)", q(self.final_q)),
            ("final error", f"{self.final_error:.3g}"),
            ("model evaluations", f"{self.effort['model_evaluations']:,.0f}"),
        ]
        body = "".join(f"<tr><th>{h}</th><td>{html.escape(v)}</td></tr>" for h, v in rows)
        return f"<p><b>{html.escape(self.robot)}</b>: {q(self.start_q)} to {q(self.goal_q)}</p><table>{body}</table>"
