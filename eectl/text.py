"""Human-readable summaries of the result documents (stdout of the CLI)."""

from __future__ import annotations

from eectl.results import Accessibility, Analysis, ControllabilityTest, RankCondition, SteerResult

FORM_NAMES = {"caplygin": "Caplygin (16)-(17)", "triangular": "triangular (11)-(12)", "general": "general (8)-(9)"}


def _percent(x: float) -> str:
    return f"{100 * x:.1f} %"


def analysis_summary(a: Analysis) -> str:
    """The stdout table of `eectl analyze`."""
    lines = [
        f"{a.robot}: {a.title}  (n = {a.n}, m = {a.m}, {a.plane} plane)",
        f"  B = {_rows(a.B)}",
        f"  c = {_column(a.c)}",
        f"  e = {_column(a.e)}",
        f"  J = {_rows(a.J)}",
    ]
    for p in a.partitions:
        lines.append("")
        lines.append(f"q_b = ({', '.join(p.passive)}), q_a = ({', '.join(p.active)})")
        rank = p.rank_condition
        lines.append(f"  rank condition (5): det = {_shown(rank.determinant)}" + _where(rank))
        if not p.admissible:
            lines.append(f"  not admissible: {p.note}")
            continue
        lines.append(f"  Assumption 1: {'yes' if p.assumption1 else 'no'} ({p.assumption1_detail})")
        lines.append(f"  form: {FORM_NAMES[p.form]} -- {p.form_summary}")
        for r in p.reasons:
            lines.append(f"    [{'x' if r.holds else ' '}] {r.statement}")
        lines.append(f"  f~ = {_column(p.f_tilde)}")
        lines.append(f"  G~ = {_rows(p.G_tilde)}")
        stlc = p.stlc
        for jk, value in (p.psi or {}).items():
            lines.append(f"  psi_{jk.replace(',', '')} = {_shown(value)}")
        if stlc.available:
            over = ", ".join(stlc.grid_coordinates) or "no coordinate"
            lines.append(
                f"  STLC, condition {stlc.condition} with j = {stlc.j}, k = {stlc.k}: "
                f"holds at {_percent(stlc.fraction_holds)} of {stlc.grid_points} grid points over ({over}), "
                f"singular at {_percent(stlc.fraction_singular)} -> {_verdict(stlc)}"
            )
            lines.append(f"    {stlc.reason}; equilibria: {stlc.equilibria}")
            lines.append(_accessibility(stlc.accessibility))
            if stlc.accessibility_ranks:
                ranks = ", ".join(map(str, stlc.accessibility_ranks))
                lines.append(f"  accessibility rank at sample equilibria: {ranks} (of {2 * a.n})")
        else:
            lines.append(f"  STLC: {stlc.reason}")
            if stlc.accessibility:
                lines.append(_accessibility(stlc.accessibility))
        change = p.stlc_input_change
        if change.available:
            lines.append(
                f"  STLC, (26) after an input change u = T v: Psi indefinite at {_percent(change.fraction_holds)} "
                f"of the grid points -> {_verdict(change)}"
            )
            lines.append(f"    {change.reason}")
            if change.T:
                T = "; ".join(", ".join(f"{x:.4g}" for x in row) for row in change.T)
                q = ", ".join(f"{x:.4g}" for x in change.sample_q)
                lines.append(f"    for example T = [{T}] at q = ({q})")
        lines.append(f"  Brockett (Prop. 4): {p.brockett}")
    return "\n".join(lines)


def _accessibility(a: Accessibility) -> str:
    return (
        f"  accessibility rank condition at rest (q, 0), fixed grid: {a.verdict} (generic rank "
        f"{a.generic_rank} of {a.state_dimension}, full at {_percent(a.fraction_full_rank)} "
        f"of {a.points} regular points)"
        + (
            "; so not STLC: the rank condition is necessary for analytic systems"
            if a.verdict == "not accessible"
            else ""
        )
    )


def _verdict(test: ControllabilityTest) -> str:
    """The verdict, with its exceptional set where there is one."""
    where = test.exceptional_set
    return f"{test.verdict} (except where {_shown(where)})" if where else test.verdict


def _where(rank: RankCondition) -> str:
    if rank.everywhere:
        return "  (vanishes everywhere)"
    if rank.equation is None:
        return "  (never vanishes)"
    sols = "; ".join(f"{q} in {{{', '.join(f'{v:.4g}' for v in vals)}}}" for q, vals in rank.solutions.items())
    return f"  (fails where {_shown(rank.equation)}" + (f": {sols} in range" if sols else "") + ")"


def _rows(rows) -> str:
    return "[" + "; ".join(", ".join(_shown(x) for x in r) for r in rows) + "]"


def _column(col) -> str:
    return "[" + "; ".join(_shown(x) for x in col) + "]"


#: Formulas longer than this are named by their length on the terminal (the full expression is in
#: analysis.json): thousands of characters of f~ help nobody at a prompt.
MAX_SHOWN = 1000


def _shown(expression: str) -> str:
    if len(expression) <= MAX_SHOWN:
        return expression
    return f"<{len(expression):,} characters: see analysis.json>".replace(",", " ")


def steer_summary(s: SteerResult) -> str:
    """The stdout summary of `eectl steer`."""
    fmt = lambda v: "(" + ", ".join(f"{x:.6g}" for x in v) + ")"  # noqa: E731
    b = s.passive[0]
    lines = [
        f"{s.robot}: from q = {fmt(s.start_q)}, q' = {fmt(s.start_qd)} to q = {fmt(s.goal_q)} at rest",
        f"  passive q_b = ({', '.join(s.passive)}), form {FORM_NAMES[s.form]}: {s.choice_reason}",
        f"  phase 1: {s.phase1_time:.6g} s (time-optimal bang-bang, |u_i| <= "
        f"{', '.join(f'{g:g}' for g in s.options['phase1_gain'])})",
    ]
    for i, c in enumerate(s.cycles, 1):
        lines.append(
            f"  cycle {i}: U = ({c.U[0]:.6g}, {c.U[1]:.6g}), {c.duration:g} s, "
            f"change of {b}: {c.position_change:.6g}, of d{b}: {c.velocity_change:.6g}"
        )
    if not s.cycles:
        lines.append("  phase 2: not needed")
    lines += [
        f"  total time {s.total_time:.6g} s",
        f"  reached on the full model (3): q = {fmt(s.final_q)}, q' = {fmt(s.final_qd)}",
        f"  final error {s.final_error:.3g}, largest |F| {s.max_force:.6g} N",
    ]
    if s.execution:
        run = s.execution
        on = f"plant {run['plant']['robot']}" if run["plant"] else "the model"
        how = f"sampled every {s.options['dt']:g} s" if run["sampled"] else "continuous F"
        noise = f", measurement noise {run['noise']:g} (seed {run['seed']})" if run["noise"] else ""
        lines.append(
            f"  run on {on} ({how}{noise}): q = {fmt(run['final_state']['q'])}, "
            f"error {run['final_error']:.3g} (trajectory.csv is this run)"
        )
    if s.timing:
        lines.append(
            f"  plan {1000 * s.timing['plan_s']:.1f} ms, verification {1000 * s.timing['verify_s']:.0f} ms"
            + (" (when computed; read from the cache)" if s.timing.get("cached") else "")
        )
    return "\n".join(lines)
