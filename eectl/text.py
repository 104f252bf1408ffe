"""Human-readable summaries of the result documents (stdout of the CLI)."""

from __future__ import annotations

FORM_NAMES = {"caplygin": "Caplygin (16)-(17)", "triangular": "triangular (11)-(12)", "general": "general (8)-(9)"}


def _percent(x: float) -> str:
    return f"{100 * x:.1f} %"


def analysis_summary(doc: dict) -> str:
    """The stdout table of `eectl analyze`."""
    lines = [
        f"{doc['robot']}: {doc['title']}  (n = {doc['n']}, m = {doc['m']}, {doc['plane']} plane)",
        f"  B = {_rows(doc['B']['str'])}",
        f"  c = {_column(doc['c']['str'])}",
        f"  e = {_column(doc['e']['str'])}",
        f"  J = {_rows(doc['J']['str'])}",
    ]
    for p in doc["partitions"]:
        lines.append("")
        lines.append(f"q_b = ({', '.join(p['passive'])}), q_a = ({', '.join(p['active'])})")
        rank = p["rank_condition"]
        lines.append(f"  rank condition (5): det = {_shown(rank['determinant']['str'])}" + _where(rank))
        if not p["admissible"]:
            lines.append(f"  not admissible: {p['note']}")
            continue
        lines.append(f"  Assumption 1: {'yes' if p['assumption1'] else 'no'} ({p['assumption1_detail']})")
        lines.append(f"  form: {FORM_NAMES[p['form']]} -- {p['form_summary']}")
        for r in p["reasons"]:
            lines.append(f"    [{'x' if r['holds'] else ' '}] {r['statement']}")
        lines.append(f"  f~ = {_column(p['f_tilde'])}")
        lines.append(f"  G~ = {_rows(p['G_tilde'])}")
        stlc = p["stlc"]
        if p["psi"] is not None:
            for jk, value in p["psi"].items():
                lines.append(f"  psi_{jk.replace(',', '')} = {_shown(value)}")
        if stlc["available"]:
            grid = stlc["grid"]
            over = ", ".join(grid["coordinates"]) or "no coordinate"
            lines.append(
                f"  STLC, condition {stlc['condition']} with j = {stlc['j']}, k = {stlc['k']}: "
                f"holds at {_percent(stlc['fraction_holds'])} of {grid['points']} grid points over ({over}), "
                f"singular at {_percent(stlc['fraction_singular'])} -> {_verdict(stlc)}"
            )
            lines.append(f"    {stlc['verdict_reason']}; equilibria: {stlc['equilibria']}")
            ranks = ", ".join(str(r["rank"]) for r in stlc["accessibility_rank"])
            lines.append(_accessibility(stlc["accessibility"]))
            if ranks:
                lines.append(f"  accessibility rank at sample equilibria: {ranks} (of {2 * doc['n']})")
        else:
            lines.append(f"  STLC: {stlc['explanation']}")
            if "accessibility" in stlc:
                lines.append(_accessibility(stlc["accessibility"]))
        change = p.get("stlc_input_change")
        if change and change["available"]:
            lines.append(
                f"  STLC, (26) after an input change u = T v: Psi indefinite at {_percent(change['fraction_holds'])} "
                f"of the grid points -> {_verdict(change)}"
            )
            lines.append(f"    {change['verdict_reason']}")
            if change["T"]:
                T = "; ".join(", ".join(f"{x:.4g}" for x in row) for row in change["T"])
                q = ", ".join(f"{x:.4g}" for x in change["sample_q"])
                lines.append(f"    for example T = [{T}] at q = ({q})")
        lines.append(f"  Brockett (Prop. 4): {p['brockett']['verdict']}")
    return "\n".join(lines)


def _accessibility(a) -> str:
    return (f"  accessibility rank condition at rest (q, 0), fixed grid: {a['verdict']} (generic rank "
            f"{a['generic_rank']} of {a['state_dimension']}, full at {_percent(a['fraction_full_rank'])} "
            f"of {a['points']} regular points)"
            + ("; so not STLC: the rank condition is necessary for analytic systems"
               if a["verdict"] == "not accessible" else ""))


def _verdict(test) -> str:
    """The verdict, with its exceptional set where there is one."""
    where = test.get("exceptional_set")
    return f"{test['verdict']} (except where {_shown(where)})" if where else test["verdict"]


def _where(rank) -> str:
    if rank["everywhere"]:
        return "  (vanishes everywhere)"
    if rank["equation"] is None:
        return "  (never vanishes)"
    sols = "; ".join(f"{q} in {{{', '.join(f'{v:.4g}' for v in vals)}}}" for q, vals in rank["solutions"].items())
    return f"  (fails where {_shown(rank['equation'])}" + (f": {sols} in range" if sols else "") + ")"


def _rows(rows) -> str:
    return "[" + "; ".join(", ".join(_shown(x) for x in r) for r in rows) + "]"


def _column(col) -> str:
    flat = [x[0] if isinstance(x, list) else x for x in col]
    return "[" + "; ".join(_shown(x) for x in flat) + "]"


#: Formulas longer than this are named by their length on the terminal (the full expression is in
#: analysis.json): thousands of characters of f~ help nobody at a prompt.
MAX_SHOWN = 1000


def _shown(expression: str) -> str:
    if len(expression) <= MAX_SHOWN:
        return expression
    return f"<{len(expression):,} characters: see analysis.json>".replace(",", " ")


def steer_summary(doc: dict) -> str:
    """The stdout summary of `eectl steer`."""
    fmt = lambda v: "(" + ", ".join(f"{x:.6g}" for x in v) + ")"  # noqa: E731
    lines = [
        f"{doc['robot']}: from q = {fmt(doc['start']['q'])}, q' = {fmt(doc['start']['qd'])} "
        f"to q = {fmt(doc['goal']['q'])} at rest",
        f"  passive q_b = ({', '.join(doc['passive'])}), form {FORM_NAMES[doc['form']]}: "
        f"{doc['partition_choice']['reason']}",
        f"  phase 1: {doc['phase1_time']:.6g} s (time-optimal bang-bang, |u_i| <= "
        f"{', '.join(f'{g:g}' for g in doc['options']['phase1_gain'])})",
    ]
    for i, c in enumerate(doc["cycles"], 1):
        lines.append(
            f"  cycle {i}: U = ({c['U'][0]:.6g}, {c['U'][1]:.6g}), {c['duration']:g} s, "
            f"change of {doc['passive'][0]}: {c['position_change']:.6g}, of d{doc['passive'][0]}: {c['velocity_change']:.6g}"
        )
    if not doc["cycles"]:
        lines.append("  phase 2: not needed")
    lines += [
        f"  total time {doc['total_time']:.6g} s",
        f"  reached on the full model (3): q = {fmt(doc['final_state']['q'])}, q' = {fmt(doc['final_state']['qd'])}",
        f"  final error {doc['final_error']:.3g}, largest |F| {doc['max_force']:.6g} N",
        f"  plan {1000 * doc['timing']['plan_s']:.1f} ms, verification {1000 * doc['timing']['verify_s']:.0f} ms",
    ]
    return "\n".join(lines)
