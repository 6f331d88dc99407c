"""The fleet page: one static HTML file (no server, no script, no external file), a table of
units worst first, each with its RHI over its recent sessions as inline SVG."""

from __future__ import annotations

from collections.abc import Sequence
from html import escape

from robodiag_fleet.grading import UnitState
from robodiag_fleet.records import Session

COLOURS = {"FAULT": "#c62828", "WARN": "#ef6c00", "OK": "#2e7d32"}


def sparkline(history: Sequence[Session], width: int = 160, height: int = 36) -> str:
    """Inline SVG of RHI per session (0 at the bottom, 1 at the top), faults as red dots."""
    points = [(i, s) for i, s in enumerate(history)]
    n = max(len(points) - 1, 1)

    def xy(i: int, value: float) -> tuple[float, float]:
        return 4 + (width - 8) * i / n, height - 3 - (height - 6) * min(max(value, 0.0), 1.0)

    line = " ".join(f"{x:.1f},{y:.1f}" for x, y in
                    (xy(i, s.rhi) for i, s in points if s.rhi is not None))
    parts = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}" '
             f'role="img" aria-label="RHI over {len(history)} sessions">',
             f'<rect width="{width}" height="{height}" fill="#fafafa" stroke="#ddd"/>']
    if line:
        parts.append(f'<polyline points="{line}" fill="none" stroke="#1565c0" '
                     'stroke-width="1.5"/>')
    for i, s in points:
        x, y = xy(i, s.rhi if s.rhi is not None else 0.0)
        colour = COLOURS["FAULT"] if s.fault else "#1565c0"
        if s.rhi is not None or s.fault:
            parts.append(f'<circle cx="{x:.1f}" cy="{y:.1f}" r="2.5" fill="{colour}"/>')
    parts.append("</svg>")
    return "".join(parts)


def render(robot: str, states: Sequence[UnitState], histories: dict[str, list[Session]],
           recent: int, generated: str) -> str:
    """The page for `states` (already worst first)."""
    counts = {k: sum(s.state == k for s in states) for k in COLOURS}
    worst = states[0] if states else None
    rows = []
    for s in states:
        rhi = "-" if s.rhi is None else f"{s.rhi:.3f}"
        rows.append(
            f'<tr class="unit {s.state.lower()}" data-unit="{escape(s.unit)}" '
            f'data-state="{s.state}"><td class="name">{escape(s.unit)}</td>'
            f'<td class="state" style="background:{COLOURS[s.state]};color:#fff">{s.state}</td>'
            f"<td>{rhi}</td><td>{escape(s.rhi_level or '-')}</td>"
            f"<td>{'-' if s.joint is None else s.joint}</td>"
            f"<td>{escape(s.diagnosis or '-')}</td><td>{escape(s.last_judged)} UTC</td>"
            f"<td>{s.sessions}</td><td>{sparkline(histories[s.unit][-recent:])}</td></tr>")
    if worst is not None:
        what = ", ".join(x for x in (
            f"joint {worst.joint}" if worst.joint is not None else "",
            worst.diagnosis or "", f"RHI {worst.rhi:.3f}" if worst.rhi is not None else "") if x)
        attention = (f'<p id="worst">Needs attention first: <strong>{escape(worst.unit)}'
                     f"</strong> ({worst.state}{', ' + escape(what) if what else ''})</p>")
    else:
        attention = '<p id="worst">No unit has been judged yet.</p>'
    summary = " · ".join(f'<span class="count {k.lower()}">{counts[k]} {k}</span>'
                         for k in COLOURS)
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8">
<title>robodiag fleet: {escape(robot)}</title>
<style>
body {{font-family: sans-serif; margin: 2em; color: #222}}
table {{border-collapse: collapse}} td, th {{padding: 4px 10px; border-bottom: 1px solid #ddd;
text-align: left; vertical-align: middle}} th {{background: #f0f0f0}}
.state {{font-weight: bold; text-align: center}} #worst {{font-size: 1.2em}}
</style></head>
<body>
<h1>Fleet of {escape(robot)}: {len(states)} units</h1>
<p id="counts">{summary}</p>
{attention}
<table id="fleet">
<thead><tr><th>unit</th><th>state</th><th>RHI</th><th>level</th><th>joint</th>
<th>diagnosis</th><th>last judged</th><th>sessions</th><th>RHI, last {recent} sessions</th>
</tr></thead>
<tbody>
{chr(10).join(rows)}
</tbody></table>
<p><small>Worst first: FAULT (the latest session found a fault), WARN (the latest RHI level
is not a healthy one), OK. Generated {escape(generated)} UTC by robodiag.</small></p>
</body></html>
"""
