"""Helpers of the typed results (`results`, `study_results`): nested dicts and lists frozen into
read-only mappings and tuples and back, and a notebook's HTML table."""

from __future__ import annotations

import html
from types import MappingProxyType


def frozen(value):
    """Nested dicts and lists as read-only mappings and tuples."""
    if isinstance(value, dict):
        return MappingProxyType({k: frozen(v) for k, v in value.items()})
    if isinstance(value, list):
        return tuple(frozen(v) for v in value)
    return value


def thawed(value):
    """`frozen`'s inverse: plain dicts and lists."""
    if isinstance(value, MappingProxyType):
        return {k: thawed(v) for k, v in value.items()}
    if isinstance(value, tuple):
        return [thawed(v) for v in value]
    return value


def html_table(head: str, columns, rows) -> str:
    """A notebook's table: a heading, the columns' names and the rows, every text escaped."""
    names = "".join(f"<th>{html.escape(str(c))}</th>" for c in columns)
    body = "".join("<tr>" + "".join(f"<td>{html.escape(str(c))}</td>" for c in row) + "</tr>" for row in rows)
    return f"<p><b>{html.escape(head)}</b></p><table><tr>{names}</tr>{body}</table>"
