"""Typed, immutable results of the studies: ``RobustnessResult`` reads a ``robustness.json``
document and ``SweepResult`` a ``sweep.json``, without sympy or numpy; ``to_document()`` gives
the document back unchanged (as `results` does for the analysis and the plan)."""

from __future__ import annotations

from dataclasses import dataclass, field
from types import MappingProxyType

from eectl.store.frozen import frozen, html_table, thawed


@dataclass(frozen=True)
class Run:
    """One trial's run on its plant (open loop or re-planned): the distance to the goal at rest
    (norm and largest coordinate), why it failed, and re-planned, whether it reached the
    tolerance and after how many cycles."""

    error: float | None  # None: the run failed
    largest: float | None
    failed: str | None = None
    reached: bool | None = None  # re-planned only
    cycles: int | None = None

    @classmethod
    def from_document(cls, d) -> Run:
        return cls(d["error"], d["largest"], d.get("failed"), d.get("reached"), d.get("cycles"))


@dataclass(frozen=True)
class Trial:
    """One plant of the Monte Carlo: its factors (in the order of `RobustnessResult.factors`) and runs."""

    index: int
    factors: tuple[float, ...]
    open_loop: Run
    replanned: Run | None


@dataclass(frozen=True)
class Distribution:
    """The final errors of one run over the trials: median, 95th percentile, worst (None: a failed
    trial among them), the fraction within the tolerance, the failed trials and, re-planned, the
    cycles' median, 95th percentile and largest (None: every trial failed)."""

    median: float | None
    p95: float | None
    worst: float | None
    within_tolerance: float
    failed: int
    cycles: tuple[float | None, float | None, int | None] | None = None

    @classmethod
    def from_document(cls, d) -> Distribution:
        c = d.get("cycles")
        cycles = None if c is None else (c["median"], c["p95"], c["max"])
        return cls(d["median"], d["p95"], d["worst"], d["within_tolerance"], d["failed"], cycles)


@dataclass(frozen=True)
class RobustnessResult:
    """The result of `eectl robustness` (robustness.json): the file's plan run on ``trials`` plants
    whose link parameters are each times a factor uniform in [1 - perturb, 1 + perturb]."""

    robot: str
    content_hash: str
    start: MappingProxyType  # the task: q and qd at the start and the goal, the plan's q_b
    goal: MappingProxyType
    passive: tuple[str, ...]
    nominal_error: float  # the plan's error on the model itself
    perturb: float
    trials: int
    seed: int
    factors: tuple[str, ...]  # "mass of q2", ...
    tolerance: float
    open_loop: Distribution
    replanned: Distribution | None  # with re-planning only
    max_cycles: int | None
    results: tuple[Trial, ...]
    document: MappingProxyType = field(repr=False, compare=False)

    @classmethod
    def from_document(cls, doc: dict) -> RobustnessResult:
        """From a ``robustness.json`` document (no sympy, no numpy)."""
        task = doc["task"]
        return cls(
            robot=doc["robot"],
            content_hash=doc["content_hash"],
            start=frozen(task["start"]),
            goal=frozen(task["goal"]),
            passive=tuple(task["passive"]),
            nominal_error=task["nominal_error"],
            perturb=doc["perturb"],
            trials=doc["trials"],
            seed=doc["seed"],
            factors=tuple(doc["factors"]),
            tolerance=doc["tolerance"],
            open_loop=Distribution.from_document(doc["open_loop"]),
            replanned=Distribution.from_document(doc["replanned"]) if "replanned" in doc else None,
            max_cycles=doc.get("max_cycles"),
            results=tuple(
                Trial(
                    r["trial"],
                    tuple(r["factors"]),
                    Run.from_document(r["open_loop"]),
                    Run.from_document(r["replanned"]) if "replanned" in r else None,
                )
                for r in doc["results"]
            ),
            document=frozen(doc),
        )

    def to_document(self) -> dict:
        """The ``robustness.json`` document this was read from, as plain dicts and lists."""
        return thawed(self.document)

    @property
    def runs(self) -> tuple[tuple[str, Distribution], ...]:
        """("open_loop", its distribution) and, with re-planning, ("replanned", its distribution)."""
        return (("open_loop", self.open_loop),) + ((("replanned", self.replanned),) if self.replanned else ())

    def _repr_html_(self) -> str:
        shown = lambda x: "-" if x is None else f"{x:.3g}"  # noqa: E731
        columns = ("run", "median error", "95th percentile", "worst", "within tolerance", "failed")
        rows = [
            (
                name.replace("_", " "),
                shown(d.median),
                shown(d.p95),
                shown(d.worst),
                f"{d.within_tolerance:.1%}",
                d.failed,
            )
            for name, d in self.runs
        ]
        head = f"{self.robot}: {self.trials} plants, factors in [{1 - self.perturb:g}, {1 + self.perturb:g}]"
        return html_table(head, columns, rows)


@dataclass(frozen=True)
class ExactFinding:
    """One choice of q_b at one sweep point as `analyze` decides it (``exact``): form and verdicts."""

    admissible: bool
    form: str | None
    condition26: str | None  # the verdict of (26); None: not available
    input_change: str | None


@dataclass(frozen=True)
class SweptPartition:
    """One choice of q_b at one sweep point: the share of the grid where (5) fails, the form, and
    the shares where (26) holds (best pair, 1-based) and where Psi is indefinite (m = 2)."""

    passive: tuple[str, ...]
    admissible: bool
    singular: float
    form: str | None
    condition26: float | None  # None: not admissible, or n - m > 1 (``note``)
    pair: tuple[int, int] | None
    input_change: float | None
    note: str | None
    exact: ExactFinding | None  # with ``exact`` only

    @classmethod
    def from_document(cls, d) -> SweptPartition:
        e = d.get("exact")
        exact = None
        if e is not None:
            exact = ExactFinding(e["admissible"], e.get("form"), e.get("condition26"), e.get("input_change"))
        return cls(
            passive=tuple(d["passive"]),
            admissible=d["admissible"],
            singular=d["singular"],
            form=d.get("form"),
            condition26=d.get("condition26"),
            pair=tuple(d["pair"]) if "pair" in d else None,
            input_change=d.get("input_change"),
            note=d.get("note"),
            exact=exact,
        )


@dataclass(frozen=True)
class SweepPoint:
    """One point of the parameters' grid: its values, in the order of `SweepResult.parameters`."""

    values: tuple[float, ...]
    partitions: tuple[SweptPartition, ...]


@dataclass(frozen=True)
class SweepResult:
    """The result of `eectl sweep` (sweep.json): every choice of q_b at every point of the product
    of the swept parameters' values."""

    robot: str
    content_hash: str
    parameters: tuple[tuple[str, tuple[float, ...]], ...]  # (name, its values)
    exact: bool
    grid_coordinates: tuple[str, ...]  # the configuration grid's coordinates
    points_per_coordinate: int
    tolerances: MappingProxyType  # psi_zero, singular, form_dependence
    points: tuple[SweepPoint, ...]
    document: MappingProxyType = field(repr=False, compare=False)

    @classmethod
    def from_document(cls, doc: dict) -> SweepResult:
        """From a ``sweep.json`` document (no sympy, no numpy)."""
        grid = doc["configuration_grid"]
        return cls(
            robot=doc["robot"],
            content_hash=doc["content_hash"],
            parameters=tuple((p["name"], tuple(p["values"])) for p in doc["parameters"]),
            exact=doc["exact"],
            grid_coordinates=tuple(grid["coordinates"]),
            points_per_coordinate=grid["points_per_coordinate"],
            tolerances=frozen(doc["tolerances"]),
            points=tuple(
                SweepPoint(tuple(p["values"]), tuple(SweptPartition.from_document(x) for x in p["partitions"]))
                for p in doc["points"]
            ),
            document=frozen(doc),
        )

    def to_document(self) -> dict:
        """The ``sweep.json`` document this was read from, as plain dicts and lists."""
        return thawed(self.document)

    @property
    def names(self) -> tuple[str, ...]:
        """The swept parameters' names."""
        return tuple(name for name, _ in self.parameters)

    def _repr_html_(self) -> str:
        share = lambda x: "-" if x is None else f"{x:.1%}"  # noqa: E731
        rows = []
        for p in self.points:
            rows += [
                (*(f"{v:g}" for v in p.values), ", ".join(x.passive), x.form or "not admissible", share(x.condition26))
                for x in p.partitions
            ]
        ranges = ", ".join(f"{n} in [{v[0]:g}, {v[-1]:g}] ({len(v)})" for n, v in self.parameters)
        head = f"{self.robot}: {len(self.points)} parameter points, {ranges}"
        return html_table(head, (*self.names, "q_b", "form", "(26) holds"), rows)
