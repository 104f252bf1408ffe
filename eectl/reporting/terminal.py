"""The terminal: the tables of `eectl analyze` and `eectl steer` (stdout) and the progress lines (stderr).

The tables are drawn with rich into a string.  Off a terminal (a pipe, a file, CI, click's test
runner) they are plain text, no escape codes, at the fixed width PLAIN_WIDTH whatever the
environment says; on a terminal they take its width, with bold headings.
"""

from __future__ import annotations

import io
import math
import re
import sys
import time

from rich import box
from rich.console import Console
from rich.progress import BarColumn, TextColumn
from rich.progress import Progress as Bar
from rich.table import Column, Table

from eectl.defaults import TIP_FORCE
from eectl.store.results import (
    Accessibility,
    Analysis,
    ControllabilityTest,
    PartitionResult,
    RankCondition,
    SteerResult,
    phase1_bounds,
)
from eectl.store.study_results import RobustnessResult, SweepResult

#: Columns of the output off a terminal: the analysis table (7 columns, det (5) up to DET_SHOWN
#: characters) fits without breaking a verdict, and 120 columns (the width of this project's code)
#: read whole in a CI log, a pager or an editor.
PLAIN_WIDTH = 120

FORM_NAMES = {"caplygin": "Čaplygin (16)-(17)", "triangular": "triangular (11)-(12)", "general": "general (8)-(9)"}

#: Formulas longer than this are named by their length on the terminal (the full expression is in
#: analysis.json): thousands of characters of f~ help nobody at a prompt.
MAX_SHOWN = 1000
#: The longest det (5) shown whole in the analysis table (the detail below gives it whole).
DET_SHOWN = 36
#: Where the values of a detail grid start (its labels, up to 18 characters, and the padding).
VALUE_COLUMN = 24


#: Characters that would act on a terminal instead of showing: C0 and C1 controls, DEL, the
#: bidirectional overrides (as `eectl.model.robot` refuses in a robot file's strings).
_CONTROL = re.compile("[\x00-\x1f\x7f-\x9f\u061c\u200e\u200f\u202a-\u202e\u2066-\u2069]")


def printable(text: str) -> str:
    """``text`` with every control character written as its escape (``\\x1b``): one inert line."""
    return _CONTROL.sub(lambda m: m.group().encode("unicode_escape").decode("ascii"), text)


def _percent(x: float) -> str:
    return f"{100 * x:.1f} %"


def _render(*parts, width: int = PLAIN_WIDTH, color: bool = False) -> str:
    """Rich renderables as text of ``width`` columns; ANSI styles only with ``color``."""
    console = Console(
        file=io.StringIO(),
        width=width,
        color_system="standard" if color else None,
        force_terminal=color,
        legacy_windows=False,
        markup=False,
        emoji=False,
        highlight=False,
    )
    for part in parts:
        console.print(part)
    return "\n".join(line.rstrip() for line in console.file.getvalue().rstrip("\n").splitlines())


#: Below this width a table drops its frame (and keeps a rule under its head) so that 80 columns
#: hold the analysis table without breaking a word.
FRAMED_WIDTH = 100


def _table(width: int) -> Table:
    if width >= FRAMED_WIDTH:
        return Table(box=box.SQUARE, header_style="bold")
    return Table(box=box.SIMPLE_HEAD, header_style="bold", show_edge=False, collapse_padding=True, pad_edge=False)


def _details() -> Table:
    """A two-column grid: a label, and its value wrapped in the rest of the width."""
    grid = Table.grid(padding=(0, 2), pad_edge=True)
    grid.add_column(style="bold", no_wrap=True)
    grid.add_column(overflow="fold")
    return grid


def _matrix(rows, room: int):
    """Rows of entries between brackets, aligned in columns three spaces apart; entry by entry,
    ``(i,j)  entry``, when a row would not fit in ``room`` columns."""
    entries = [[_shown(x) for x in r] for r in rows]
    if max(sum(len(x) + 3 for x in r) for r in entries) + 1 > room:
        listed = Table.grid(padding=(0, 2))
        listed.add_column(no_wrap=True)
        listed.add_column(overflow="fold")
        for i, r in enumerate(entries, 1):
            for j, x in enumerate(r, 1):
                listed.add_row(f"({i},{j})", x)
        return listed
    grid = Table.grid(padding=(0, 1))
    grid.add_column(no_wrap=True)
    for i in range(len(entries[0])):
        if i:
            grid.add_column(width=1)  # a spacer: entries hold spaces too
        grid.add_column(overflow="fold")
    grid.add_column(no_wrap=True)
    for r in entries:
        grid.add_row("[", *[cell for i, x in enumerate(r) for cell in ([""] if i else []) + [x]], "]")
    return grid


# ----------------------------------------------------------------------------
# eectl analyze


def analysis_summary(a: Analysis, width: int = PLAIN_WIDTH, color: bool = False) -> str:
    """The stdout of `eectl analyze`: the model, a table of the partitions, then each partition's detail."""
    room = width - VALUE_COLUMN
    model = _details()
    for name, rows in (("B", a.B), ("c", [[x] for x in a.c]), ("e", [[x] for x in a.e]), ("J", a.J)):
        model.add_row(f"{name} =", _matrix(rows, room))
    inputs = "" if a.inputs == TIP_FORCE else f": {', '.join(a.inputs)}"
    head = f"{printable(a.robot)}: {printable(a.title)}  (n = {a.n}, m = {a.m}{inputs}, {a.plane} plane)"
    details = [part for p in a.partitions for part in _partition_details(a, p, room)]
    counts = _condition_counts(a)
    return _render(head, model, "", _partition_table(a, width), *counts, *details, width=width, color=color)


def _condition_counts(a: Analysis) -> list[str]:
    """Under the table, how many parameter conditions each choice has (when they were asked for)."""
    if all(p.parameter_conditions is None for p in a.partitions):
        return []
    counts = ", ".join(f"({', '.join(p.passive)}) {len(p.parameter_conditions or ())}" for p in a.partitions)
    return [f"parameter conditions (where a decision changes): {counts}; each listed under its choice of q_b"]


def _add_conditions(d: Table, p: PartitionResult) -> None:
    """Every parameter condition of a partition: the decision, its equation (or, without one, how it
    was decided) and what changes."""
    for c in p.parameter_conditions or ():
        d.add_row(f"condition {c.decision}", f"{_shown(c.equation) if c.equation else c.method}\n{c.effect}")


def _partition_table(a: Analysis, width: int) -> Table:
    table = _table(width)
    for name in ("q_b", "admissible", "form", "det (5)", "STLC (26)", "input change", "Brockett"):
        table.add_column(name)
    for p in a.partitions:
        det = _short(p.rank_condition.determinant, DET_SHOWN)
        if not p.admissible:
            table.add_row(f"({', '.join(p.passive)})", "no", "-", det, "-", "-", "-")
            continue
        table.add_row(
            f"({', '.join(p.passive)})",
            "yes",
            FORM_NAMES[p.form].replace(" ", "\n"),
            det,
            _cell(p.stlc, p.stlc.condition if p.stlc.available else None),
            _cell(p.stlc_input_change, None),
            "holds" if p.brockett_holds else "fails",
        )
    return table


def _cell(test: ControllabilityTest, condition: str | None) -> str:
    """A verdict and the fraction of the grid where its condition holds."""
    if not test.available:
        return "not available"
    label = f"{condition}, " if condition and len(condition) <= 4 else "at "
    return f"{test.verdict}\n{label}{_percent(test.fraction_holds)}"


def _partition_details(a: Analysis, p: PartitionResult, room: int) -> list:
    """A blank line, the partition's heading and the grid of its results."""
    d = _details()
    heading = f"q_b = ({', '.join(p.passive)}), q_a = ({', '.join(p.active)})"
    rank = p.rank_condition
    d.add_row("rank condition (5)", f"det = {_shown(rank.determinant)}; {_where(rank)}")
    if not p.admissible:
        d.add_row("not admissible", p.note)
        _add_conditions(d, p)
        return ["", heading, d]
    d.add_row("Assumption 1", f"{'yes' if p.assumption1 else 'no'} ({p.assumption1_detail})")
    reasons = "\n".join(f"[{'x' if r.holds else ' '}] {r.statement}" for r in p.reasons)
    d.add_row("form", f"{FORM_NAMES[p.form]} -- {p.form_summary}\n{reasons}")
    d.add_row("f~ =", _matrix([[x] for x in p.f_tilde], room))
    d.add_row("G~ =", _matrix(p.G_tilde, room))
    for jk, value in (p.psi or {}).items():
        d.add_row(f"psi_{jk.replace(',', '')} =", _shown(value))
    stlc = p.stlc
    if stlc.available:
        over = ", ".join(stlc.grid_coordinates) or "no coordinate"
        d.add_row(
            f"STLC, {stlc.condition}" if len(stlc.condition) <= 4 else "STLC",
            (f"condition {stlc.condition}\n" if len(stlc.condition) > 4 else "")
            + f"j = {stlc.j}, k = {stlc.k}: holds at {_percent(stlc.fraction_holds)} of {stlc.grid_points} "
            f"grid points over ({over}), singular at {_percent(stlc.fraction_singular)} -> {_verdict(stlc)}\n"
            f"{stlc.reason}\nequilibria: {stlc.equilibria}",
        )
    else:
        d.add_row("STLC", stlc.reason)
    if stlc.accessibility:
        ranks = ", ".join(map(str, stlc.accessibility_ranks))
        d.add_row(
            "accessibility",
            _accessibility(stlc.accessibility)
            + (f"\nrank at sample equilibria: {ranks} (of {2 * a.n})" if stlc.accessibility_ranks else ""),
        )
    change = p.stlc_input_change
    if change.available:
        example = ""
        if change.T:
            T = "; ".join(", ".join(f"{x:.4g}" for x in row) for row in change.T)
            example = f"\nfor example T = [{T}] at q = ({', '.join(f'{x:.4g}' for x in change.sample_q)})"
        d.add_row(
            "(26) after u = T v",
            f"Psi indefinite at {_percent(change.fraction_holds)} of the grid points -> {_verdict(change)}\n"
            f"{change.reason}{example}",
        )
    d.add_row("Brockett (Prop. 4)", p.brockett)
    _add_conditions(d, p)
    return ["", heading, d]


def _accessibility(a: Accessibility) -> str:
    if a.reason:
        where = f"{a.verdict}: {a.reason}"
        if a.points:
            where += f" (rank {a.generic_rank} of {a.state_dimension}, full at {_percent(a.fraction_full_rank)})"
    else:
        where = (
            f"rank condition at rest (q, 0), fixed grid: {a.verdict} (generic rank {a.generic_rank} of "
            f"{a.state_dimension}, full at {_percent(a.fraction_full_rank)} of {a.points} regular points)"
        )
    return where + (
        "; so not STLC: the rank condition is necessary for analytic systems" if a.verdict == "not accessible" else ""
    )


def _verdict(test: ControllabilityTest) -> str:
    """The verdict, with its exceptional set where there is one."""
    where = test.exceptional_set
    return f"{test.verdict} (except where {_shown(where)})" if where else test.verdict


def _where(rank: RankCondition) -> str:
    if rank.everywhere:
        return "vanishes everywhere"
    if rank.equation is None:
        return "never vanishes"
    sols = "; ".join(f"{q} in {{{', '.join(f'{v:.4g}' for v in vals)}}}" for q, vals in rank.solutions.items())
    return f"fails where {_shown(rank.equation)}" + (f": {sols} in range" if sols else "")


def _shown(expression: str) -> str:
    if len(expression) <= MAX_SHOWN:
        return expression
    return f"<{len(expression):,} characters: see analysis.json>".replace(",", " ")


def _short(expression: str, size: int) -> str:
    """At most ``size`` characters: the terms of a sum that fit, then an ellipsis (cut after a whole
    term, never inside a parenthesis, where the sum allows it)."""
    if len(expression) <= size:
        return expression
    depth, cuts = 0, []
    for i, char in enumerate(expression[: size - 4]):
        depth += {"(": 1, ")": -1}.get(char, 0)
        if depth == 0 and expression[i : i + 3] in (" + ", " - "):
            cuts.append(i + 3)
    return (expression[: cuts[-1]] if cuts and cuts[-1] > size // 3 else expression[: size - 2] + " ") + "…"


# ----------------------------------------------------------------------------
# eectl steer


def steer_summary(s: SteerResult, width: int = PLAIN_WIDTH, color: bool = False) -> str:
    """The stdout of `eectl steer`: the task, a table of phase 1 and the cycles, the verification."""
    fmt = lambda v: "(" + ", ".join(f"{x:.6g}" for x in v) + ")"  # noqa: E731
    b = s.passive[0]
    head = f"{printable(s.robot)}: from q = {fmt(s.start_q)}, q' = {fmt(s.start_qd)} to q = {fmt(s.goal_q)} at rest"
    partition = _details()
    partition.add_row("partition", f"q_b = ({', '.join(s.passive)}), form {FORM_NAMES[s.form]}: {s.choice_reason}")

    table = _table(width)
    table.add_column("")
    for name in ("from t (s)", "duration (s)", *(f"U{i} ({q})" for i, q in enumerate(s.active, 1)), f"change of {b}"):
        table.add_column(name, justify="right")
    table.add_column(f"change of d{b}", justify="right")
    gains = phase1_bounds(s.document) if s.document else s.options["phase1_gain"]  # slower than the gains, maybe
    bounds = (f"|u{i}| <= {g:.6g}" for i, g in enumerate(gains, 1))
    blank = [""] * (len(s.active) + 2)
    table.add_row("phase 1, bang-bang", "0", f"{s.phase1_time:.6g}", *bounds, "", "")
    for i, c in enumerate(s.cycles, 1):
        U = (f"{u:.6g}" for u in c.U)
        table.add_row(
            f"cycle {i}", f"{c.t0:.6g}", f"{c.duration:g}", *U, f"{c.position_change:.6g}", f"{c.velocity_change:.6g}"
        )
    if not s.cycles:
        table.add_row("phase 2", "", "not needed", *blank)
    table.add_section()
    table.add_row("total", "", f"{s.total_time:.6g}", *blank)

    result = _details()
    result.add_row("reached on (3)", f"q = {fmt(s.final_q)}, q' = {fmt(s.final_qd)}")
    result.add_row("final error", f"{s.final_error:.3g}")
    if s.inputs == TIP_FORCE:
        result.add_row("largest |F|", f"{s.max_force:.6g} N")
    else:
        result.add_row("largest |u|", f"{s.max_force:.6g} ({', '.join(s.inputs)}: N or N m)")
    if s.execution:
        run = s.execution
        on = f"plant {run.plant['robot']}" if run.plant else "the model"
        how = f"sampled every {s.options['dt']:g} s" if run.sampled else "continuous F"
        noise = f", measurement noise {run.noise:g} (seed {run.seed})" if run.noise else ""
        result.add_row(
            "run on " + on,
            f"q = {fmt(run.final_q)}, error {run.final_error:.3g} ({how}{noise}; trajectory.csv is this run)",
        )
        if run.replan:
            r = run.replan
            steps = ", ".join(f"{h.error:.2g}" for h in r.history)
            result.add_row(
                "re-planned",
                ("reached" if r.reached else f"stopped: {r.stopped}") + f"; error after each stretch: {steps}",
            )
    if s.timing:
        result.add_row(
            "time spent",
            f"plan {1000 * s.timing['plan_s']:.1f} ms, verification {1000 * s.timing['verify_s']:.0f} ms"
            + (" (when computed; read from the cache)" if s.timing.get("cached") else ""),
        )
    return _render(head, partition, table, result, width=width, color=color)


ROBUSTNESS_COLUMNS = ("run", "median error", "95th percentile", "worst", "within tolerance", "failed", "cycles")


def robustness_rows(result: RobustnessResult) -> list[tuple[str, ...]]:
    """A row per run (open loop, re-planned) of a robustness study, in `ROBUSTNESS_COLUMNS`."""
    number = lambda x: "-" if x is None else f"{x:.3g}"  # noqa: E731
    rows = []
    for key, r in result.runs:
        label = {"open_loop": "open loop", "replanned": "re-planned"}[key]
        shown = "" if not r.cycles else f"{number(r.cycles[0])} (p95 {number(r.cycles[1])}, max {r.cycles[2]})"
        within = f"{100 * r.within_tolerance:.1f} %"
        rows.append((label, number(r.median), number(r.p95), number(r.worst), within, str(r.failed), shown))
    return rows


def robustness_summary(result: RobustnessResult, width: int = PLAIN_WIDTH, color: bool = False) -> str:
    """The stdout of `eectl robustness`: the distribution of the final errors, open loop and re-planned."""
    head = (
        f"{result.robot}: {result.trials} plants, each of {len(result.factors)} link parameters times "
        f"U[{1 - result.perturb:g}, {1 + result.perturb:g}] (seed {result.seed}); nominal plan's error "
        f"{result.nominal_error:.2g}; tolerance {result.tolerance:g}"
    )
    table = _table(width)
    for name in ROBUSTNESS_COLUMNS:
        table.add_column(name, justify="left" if name == "run" else "right")
    for row in robustness_rows(result):
        table.add_row(*row)
    return _render(head, table, width=width, color=color)


SWEEP_COLUMNS = ("q_b", "forms (points)", "(26) holds, least", "at", "most", "at", "Psi indefinite, least", "most")


def sweep_rows(result: SweepResult) -> list[tuple[str, ...]]:
    """A row per choice of q_b of a sweep, in `SWEEP_COLUMNS`: the forms met and each fraction's range."""
    at = lambda point: ", ".join(f"{n} = {v:g}" for n, v in zip(result.names, point.values))  # noqa: E731
    out = []
    for i, first in enumerate(result.points[0].partitions):
        rows = [(p, p.partitions[i]) for p in result.points]
        forms = {}
        for _, r in rows:
            forms[r.form or "not admissible"] = forms.get(r.form or "not admissible", 0) + 1
        measured = [(p, r) for p, r in rows if r.condition26 is not None]
        if not measured:
            out.append((f"({', '.join(first.passive)})", _forms(forms), *["-"] * 6))
            continue
        low = min(measured, key=lambda pr: pr[1].condition26)
        high = max(measured, key=lambda pr: pr[1].condition26)
        change = [r.input_change for _, r in measured if r.input_change is not None]
        out.append(
            (
                f"({', '.join(first.passive)})",
                _forms(forms),
                _percent(low[1].condition26),
                at(low[0]),
                _percent(high[1].condition26),
                at(high[0]),
                _percent(min(change)) if change else "-",
                _percent(max(change)) if change else "-",
            )
        )
    return out


SWEEP_EXACT_COLUMNS = ("q_b", "forms, exact (points)", "(26) verdicts (points)", "input change verdicts (points)")


def sweep_exact_rows(result: SweepResult) -> list[tuple[str, ...]]:
    """With ``exact``: a row per choice of q_b, in `SWEEP_EXACT_COLUMNS`, counting the points of
    each form and verdict as `analyze` decided them."""
    out = []
    for i, first in enumerate(result.points[0].partitions):
        decided = [p.partitions[i].exact for p in result.points]
        counts = []
        for key in ("form", "condition26", "input_change"):
            found = {}
            for entry in decided:
                value = getattr(entry, key) if entry.admissible else "not admissible"
                found[value or "-"] = found.get(value or "-", 0) + 1
            counts.append(_forms(found))
        out.append((f"({', '.join(first.passive)})", *counts))
    return out


def sweep_summary(result: SweepResult, width: int = PLAIN_WIDTH, color: bool = False) -> str:
    """The stdout of `eectl sweep`: per choice of q_b, the forms met and the range of each fraction."""
    ranges = ", ".join(f"{name} in [{v[0]:g}, {v[-1]:g}] ({len(v)})" for name, v in result.parameters)
    head = f"{result.robot}: {len(result.points)} parameter points, {ranges}"
    table = _table(width)
    for name in SWEEP_COLUMNS:
        table.add_column(name, justify="left" if name in ("q_b", "forms (points)", "at") else "right")
    for row in sweep_rows(result):
        table.add_row(*row)
    text = _render(head, table, width=width, color=color)
    if not result.exact:
        return text
    exact = _table(width)
    for name in SWEEP_EXACT_COLUMNS:
        exact.add_column(name)
    for row in sweep_exact_rows(result):
        exact.add_row(*row)
    return text + "\n" + _render("each point analysed as analyze does (exact):", exact, width=width, color=color)


def _forms(counts: dict) -> str:
    return ", ".join(
        f"{FORM_NAMES[form].split()[0] if form in FORM_NAMES else form} ({k})" for form, k in sorted(counts.items())
    )


# ----------------------------------------------------------------------------
# progress on stderr


#: A step shows how far it is only after running this long (seconds) ...
QUIET_S = 2.0
#: ... then at most once per this many seconds, or per a tenth of its time so far, up to LONGEST_GAP_S.
EVERY_S = 1.0
LONGEST_GAP_S = 30.0


def duration(seconds: float) -> str:
    """``< 1 s``, ``7 s``, ``4 min 10 s``, ``2 h 5 min``."""
    s = round(seconds)
    if s < 1:
        return "< 1 s"
    if s < 60:
        return f"{s} s"
    if s < 3600:
        return f"{s // 60} min {s % 60} s"
    return f"{s // 3600} h {s % 3600 // 60} min"


def how_far(done: float, elapsed: float) -> str:
    """``40 % (6 s, about 9 s left)``: the fraction done, the time so far and the time left at that pace."""
    left = elapsed * (1 - done) / done if done > 0 else math.inf
    if done >= 1:
        return f"100 % ({duration(elapsed)})"
    return f"{100 * done:.0f} % ({duration(elapsed)}, " + (
        "almost done)" if left < 1 else f"about {duration(left)} left)"
    )


class Progress:
    """Progress on stderr, ``eectl: MESSAGE`` lines; called as ``progress(message)`` when a step
    starts and ``progress(message, done)`` with the fraction done of a long one (``done = 0``
    starts the clock of a fraction without a line of its own).

    The fraction of a step is shown once it has run QUIET_S seconds, with the time left at its
    pace so far: as plain lines, throttled (off a terminal, or in a worker process), or as a
    bar redrawn in place (``live``, on a terminal).  ``step`` is the last step started, for the
    message of a deadline.  Used as a context manager, it ends the bar on the way out.
    """

    def __init__(self, live: bool = False, clock=time.monotonic):
        self.step = "starting"
        self.live = live
        self._clock = clock
        self._started: dict[str, float] = {}
        self._shown: dict[str, float] = {}
        self._bar = None

    def __call__(self, message: str, done: float | None = None) -> None:
        now = self._clock()
        if done is None:
            self._end_bar()
            self.step = message
            self._started[message] = now
            self._write(message)
            return
        if done <= 0:  # the clock of a fraction that has no step line
            self._started[message] = now
            return
        elapsed = now - self._started.setdefault(message, now)
        if elapsed < QUIET_S or done >= 1:  # short, or over: the next step's line follows
            return
        if self.live:
            self._draw(message, done, elapsed)
            return
        if now - self._shown.get(message, -math.inf) >= min(LONGEST_GAP_S, max(EVERY_S, elapsed / 10)):
            self._shown[message] = now
            self._write(f"{message}: {how_far(done, elapsed)}")

    def _write(self, line: str) -> None:
        sys.stderr.write(f"eectl: {line}\n")  # one write: the lines of worker processes do not interleave
        sys.stderr.flush()

    def _draw(self, message: str, done: float, elapsed: float) -> None:
        if self._bar is None or self._bar[1] != message:
            self._end_bar()
            bar = Bar(  # the message gives way (an ellipsis) to the bar and the time left
                TextColumn(f"eectl: {message}", markup=False, table_column=Column(no_wrap=True, ratio=1)),
                BarColumn(bar_width=20),
                TextColumn("{task.fields[how_far]}", markup=False, table_column=Column(no_wrap=True)),
                console=Console(stderr=True, highlight=False),
                transient=True,
                auto_refresh=False,
                expand=True,
            )
            bar.start()
            self._bar = (bar, message, bar.add_task("", total=1.0, how_far=""))
        bar, _, task = self._bar
        bar.update(task, completed=done, how_far=how_far(done, elapsed))
        bar.refresh()

    def _end_bar(self) -> None:
        if self._bar is not None:
            self._bar[0].stop()
            self._bar = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self._end_bar()

    def __getstate__(self):
        """Sent to a worker process (``report --all``): plain lines there, two bars would collide."""
        return {**self.__dict__, "live": False, "_bar": None, "_clock": time.monotonic}
