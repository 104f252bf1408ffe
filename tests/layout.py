"""The layout checks of the figure tests: every drawn text inside the figure, no two overlapping."""

import itertools

import matplotlib
from matplotlib.text import Text

from eectl.reporting import figures


def drawn_texts(fig):
    """Every text the figure draws, with its box on the canvas: titles, axis labels, the tick labels
    inside each axis' view, annotations, legend entries, colour-bar labels."""
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    ticks, shown = set(), []
    for ax in fig.axes:
        for axis in (ax.xaxis, ax.yaxis):
            low, high = sorted(axis.get_view_interval())
            slack = 1e-9 * max(1.0, abs(low), abs(high))
            for tick in axis.get_major_ticks() + axis.get_minor_ticks():
                ticks.update({id(tick.label1), id(tick.label2)})
                if low - slack <= tick.get_loc() <= high + slack:
                    shown += [x for x in (tick.label1, tick.label2) if x.get_visible() and x.get_text()]
    shown += [
        x for x in fig.findobj(Text) if id(x) not in ticks and x.get_visible() and x.get_text().strip() and x.figure
    ]
    return [(x, x.get_window_extent(renderer)) for x in shown], fig.bbox


def overlaps(boxes):
    """The pairs of texts whose boxes share more than half a pixel each way."""
    found = []
    for (a, p), (b, r) in itertools.combinations(boxes, 2):
        if min(min(p.x1, r.x1) - max(p.x0, r.x0), min(p.y1, r.y1) - max(p.y0, r.y0)) > 0.5:
            found.append((a.get_text(), b.get_text()))
    return found


def assert_laid_out(fig, label: str, least: int = 6) -> None:
    """At least ``least`` texts, each inside the figure, no two overlapping."""
    with matplotlib.rc_context(figures.STYLE):
        boxes, canvas = drawn_texts(fig)
    assert len(boxes) >= least
    for text, box in boxes:
        assert canvas.x0 - 1 <= box.x0 and box.x1 <= canvas.x1 + 1, f"{text.get_text()!r} leaves the figure"
        assert canvas.y0 - 1 <= box.y0 and box.y1 <= canvas.y1 + 1, f"{text.get_text()!r} leaves the figure"
    assert not overlaps(boxes), label
