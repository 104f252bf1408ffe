"""Typed, immutable views of the result documents, for Python and notebooks (issue 11).

``Analysis.from_document(doc)`` reads an ``analysis.json`` document (as `eectl.analyze`
returns it, from the cache or not) without sympy; ``to_document()`` gives it back unchanged.
A notebook shows an Analysis as a table (``_repr_html_``).
"""

from __future__ import annotations

import html
from dataclasses import dataclass, field
from types import MappingProxyType


def _frozen(value):
    """Nested dicts and lists as read-only mappings and tuples."""
    if isinstance(value, dict):
        return MappingProxyType({k: _frozen(v) for k, v in value.items()})
    if isinstance(value, list):
        return tuple(_frozen(v) for v in value)
    return value


def _thawed(value):
    if isinstance(value, MappingProxyType):
        return {k: _thawed(v) for k, v in value.items()}
    if isinstance(value, tuple):
        return [_thawed(v) for v in value]
    return value


@dataclass(frozen=True)
class ControllabilityTest:
    """Condition (26) (``stlc``) or its input-change version (``stlc_input_change``), Sect. 4."""

    available: bool
    verdict: str  # "holds", "holds generically", "holds on part" or "inconclusive"
    exceptional_set: str | None  # the equation off which it holds ("holds generically")
    reason: str  # why: the verdict's reason, or why the test is not available
    j: int | None
    k: int | None
    fraction_holds: float | None  # of the grid's points
    fraction_singular: float | None

    @classmethod
    def from_document(cls, d) -> ControllabilityTest:
        return cls(
            available=d["available"],
            verdict=d["verdict"],
            exceptional_set=d.get("exceptional_set"),
            reason=d.get("verdict_reason") or d.get("explanation", ""),
            j=d.get("j"),
            k=d.get("k"),
            fraction_holds=d.get("fraction_holds"),
            fraction_singular=d.get("fraction_singular"),
        )


@dataclass(frozen=True)
class PartitionResult:
    """One choice of passive coordinates q_b: the rank condition (5), the form (Sect. 3), the
    controllability tests (Sect. 4) and Brockett's condition (Prop. 4)."""

    passive: tuple[str, ...]
    active: tuple[str, ...]
    admissible: bool
    singular_set: str | None  # the equation where (5) fails (None: never)
    form: str | None  # "caplygin", "triangular" or "general"; None when not admissible
    form_summary: str | None
    f_tilde: tuple[str, ...]
    G_tilde: tuple[tuple[str, ...], ...]
    stlc: ControllabilityTest | None
    stlc_input_change: ControllabilityTest | None
    brockett_holds: bool | None
    brockett: str | None
    document: MappingProxyType = field(repr=False, compare=False)

    @classmethod
    def from_document(cls, d) -> PartitionResult:
        ok = d["admissible"]
        return cls(
            passive=tuple(d["passive"]),
            active=tuple(d["active"]),
            admissible=ok,
            singular_set=d["rank_condition"]["equation"],
            form=d.get("form"),
            form_summary=d.get("form_summary"),
            f_tilde=tuple(d.get("f_tilde", ())),
            G_tilde=tuple(tuple(row) for row in d.get("G_tilde", ())),
            stlc=ControllabilityTest.from_document(d["stlc"]) if ok else None,
            stlc_input_change=ControllabilityTest.from_document(d["stlc_input_change"]) if ok else None,
            brockett_holds=d["brockett"]["necessary_condition_holds"] if ok else None,
            brockett=d["brockett"]["verdict"] if ok else None,
            document=_frozen(d),
        )


@dataclass(frozen=True)
class Analysis:
    """The result of `eectl analyze` for one robot file."""

    robot: str
    title: str
    n: int
    m: int
    coordinates: tuple[str, ...]
    plane: str
    partitions: tuple[PartitionResult, ...]
    document: MappingProxyType = field(repr=False, compare=False)

    @classmethod
    def from_document(cls, doc: dict) -> Analysis:
        """From an ``analysis.json`` document (no sympy, no numpy)."""
        return cls(
            robot=doc["robot"],
            title=doc["title"],
            n=doc["n"],
            m=doc["m"],
            coordinates=tuple(doc["coordinates"]),
            plane=doc["plane"],
            partitions=tuple(PartitionResult.from_document(p) for p in doc["partitions"]),
            document=_frozen(doc),
        )

    def to_document(self) -> dict:
        """The ``analysis.json`` document this was read from, as plain dicts and lists."""
        return _thawed(self.document)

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
                for test in (p.stlc, p.stlc_input_change):
                    cells.append(test.verdict + (f" (except where {test.exceptional_set})" if test.exceptional_set
                                                 else "") if test.available else "not available")
                cells.append("holds" if p.brockett_holds else "fails")
            rows.append("<tr>" + "".join(f"<td>{html.escape(str(c))}</td>" for c in cells) + "</tr>")
        head = "".join(f"<th>{h}</th>" for h in ("q_b", "form", "(5) fails where", "(26)", "(26) after u = T v",
                                                  "Brockett"))
        return (f"<p><b>{html.escape(self.robot)}</b>: {html.escape(self.title)} (n = {self.n}, m = {self.m}, "
                f"{html.escape(self.plane)} plane)</p><table><tr>{head}</tr>{''.join(rows)}</table>")
