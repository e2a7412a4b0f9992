"""The HTML report of a solved part: one self-contained file for the shop floor.

Inline SVG and CSS only (no script, no external address, nothing to fetch): the drawing with
its contacts, the contact table (coordinates, where on the drawing, torque), Q, gap and
status, the tolerance and contact regions when asked, force and wrench space, the notes, the
command line that produced it and the version.  ``index_html`` lists a batch's reports.
"""

from __future__ import annotations

import html
from datetime import UTC, datetime

from formclosure.base.status import no_grasp_line
from formclosure.display.picture import contacts_table, grasp_views, part_svg, rows_html

STYLE = """
body { font-family: sans-serif; margin: 24px; color: #222; max-width: 1100px; }
h1 { font-size: 20px; margin-bottom: 4px; }
h2 { font-size: 16px; margin-top: 22px; border-bottom: 1px solid #ccc; }
.summary { font-size: 15px; }
.views { display: flex; gap: 12px; flex-wrap: wrap; align-items: flex-start; }
table { border-collapse: collapse; font-size: 13px; }
th, td { border: 1px solid #ccc; padding: 3px 8px; text-align: left; }
th { background: #f2f2f2; }
.bad { color: #b00; }
code { background: #f6f6f6; padding: 1px 4px; }
footer { margin-top: 28px; font-size: 12px; color: #666; }
"""


def _inline(svg: str) -> str:
    """An SVG for inside HTML, where the namespace is implied (no address in the page)."""
    return svg.replace(" xmlns='http://www.w3.org/2000/svg'", "")


def _values(items: dict) -> str:
    rows = "".join(
        f"<tr><th>{html.escape(str(k))}</th><td>{html.escape(_text(v))}</td></tr>"
        for k, v in items.items()
    )
    return f"<table>{rows}</table>"


def _text(value) -> str:
    if isinstance(value, float):
        return f"{value:.7g}"
    if value is None:
        return "-"
    return str(value)


def html_report(
    doc: dict, result, part=None, regions=None, notes=(), command: str = "", version: str = ""
) -> str:
    """The report of ``formclosure solve``'s document ``doc`` for ``result`` on ``part``."""
    name = html.escape(str(doc.get("part", "part")))
    robust = doc.get("tolerance")
    if result.form_closure and robust:
        summary = (
            f"robust for &plusmn;{robust['r']:g}: worst-case Q = "
            f"{robust['worst_case_quality']:.7f} (nominal Q {doc['quality']:.7f}), "
            f"{html.escape(doc['status'])}; no placement on the part has a worst case above "
            f"{doc['upper_bound_global']:.7f} (certified gap {doc['gap']:.1e})"
        )
    elif result.form_closure:
        summary = (
            f"Q = {doc['quality']:.7f}, {html.escape(doc['status'])}; no grasp on the part "
            f"has Q above {doc['upper_bound_global']:.7f} (certified gap {doc['gap']:.1e})"
        )
    else:
        summary = f"<span class='bad'>{html.escape(no_grasp_line(doc['status']))}</span>"
    parts = _head(name, summary)
    views = []
    if part is not None:
        views.append(_inline(part_svg(part, result, regions, width=460)))
    if result.form_closure:
        views += [_inline(view) for view in grasp_views(result, 300)]
    parts.append(f"<div class='views'>{''.join(views)}</div>")
    if result.contacts:
        parts += ["<h2>Contacts</h2>", contacts_table(result.contacts)]
        parts.append(
            "<p>point: on the outline; along: distance along the outline from its first "
            "vertex; source: the drawing's entity (and where on a curve).</p>"
        )
    facts = {
        "torque scale (lambda)": doc["torque_scale"],
        "upper bound Q_f of the set (eq. 6)": doc["upper_bound"],
        "edges (part numbering)": ", ".join(doc["edges"]) or "-",
    }
    facts.update({f"search: {k}": v for k, v in doc["stats"].items()})
    parts += ["<h2>Solution</h2>", _values(facts)]
    if doc.get("constraints"):
        k = doc["constraints"]
        parts += [
            "<h2>Constraints</h2>",
            _values(
                {
                    "keep-out zones (WKT)": k["keep_out"],
                    "allowed edges": ", ".join(k["allowed_edges"] or []) or None,
                    "fixed contacts": "; ".join(f"({x:g}, {y:g})" for x, y in k["fixed"]) or None,
                }
            ),
        ]
    if doc.get("tolerance"):
        parts += ["<h2>Locator tolerance</h2>", _values(doc["tolerance"])]
    if doc.get("regions"):
        r = doc["regions"]
        rows = [
            {
                "contact": m + 1,
                "torques": f"[{t[0]:.6g}, {t[1]:.6g}]",
                "alone": f"[{a[0]:.6g}, {a[1]:.6g}]",
            }
            for m, (t, a) in enumerate(zip(r["torques"], r["alone"], strict=True))
        ]
        parts += [
            "<h2>Contact regions</h2>",
            f"<p>Q stays at least {r['fraction']:g} Q = {r['level']:.6g} while every contact "
            f"is within &plusmn;{r['tolerance']:.6g} of its place.</p>",
            rows_html(rows, ["contact", "torques", "alone"]),
        ]
    return "\n".join(parts + _tail(doc, notes, command, version))


def _head(name: str, summary: str) -> list[str]:
    return [
        "<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>",
        f"<title>formclosure: {name}</title><style>{STYLE}</style></head><body>",
        f"<h1>{name}</h1><p class='summary'>{summary}</p>",
    ]


def _tail(doc: dict, notes, command: str, version: str) -> list[str]:
    """The cross-check, the notes and the footer (the command line and the version)."""
    parts = []
    if doc.get("crosscheck"):
        parts += ["<h2>IPOPT cross-check</h2>", _values(doc["crosscheck"])]
    if notes:
        items = "".join(f"<li>{html.escape(n)}</li>" for n in notes)
        parts += ["<h2>Notes</h2>", f"<ul>{items}</ul>"]
    stamp = datetime.now(UTC).isoformat(timespec="seconds")
    parts.append(
        f"<footer><p>made by <code>{html.escape(command)}</code></p><p>formclosure "
        f"{html.escape(version)}, {stamp}</p></footer></body></html>"
    )
    return parts


def solid_html_report(doc: dict, result, notes=(), command: str = "", version: str = "") -> str:
    """The report of a solid's fixture: the four views, the contacts, Q, status and gap."""
    from formclosure.display.solid_picture import solid_contacts_table, solid_svg

    name = html.escape(str(doc.get("part", "part")))
    if result.form_closure:
        summary = (
            f"Q = {doc['quality']:.7f}, {html.escape(doc['status'])}; no placement of seven "
            f"contacts on the part has Q above {doc['upper_bound_global']:.7f} (certified "
            f"gap {doc['gap']:.1e})"
        )
    else:
        summary = f"<span class='bad'>{html.escape(no_grasp_line(doc['status']))}</span>"
    parts = _head(name, summary)
    parts.append(f"<div class='views'>{_inline(solid_svg(result.part, result, 300))}</div>")
    if result.contacts:
        parts += ["<h2>Contacts</h2>", solid_contacts_table(result.contacts)]
        parts.append("<p>point: on the face; normal: the face's inward unit normal.</p>")
    facts = {
        "torque scale (lambda)": doc["torque_scale"],
        "centre of mass": "(" + ", ".join(f"{x:.6g}" for x in doc["center"]) + ")",
        "faces (part numbering)": ", ".join(doc["faces"]) or "-",
    }
    facts.update({f"search: {k}": v for k, v in doc["stats"].items()})
    parts += ["<h2>Solution</h2>", _values(facts)]
    return "\n".join(parts + _tail(doc, notes, command, version))


def modular_html_report(doc: dict, result, notes=(), command: str = "", version: str = "") -> str:
    """The report of a modular kit's fixtures: the best on the plate, the next ones small, the
    table of the best, what was ruled out and why."""
    from formclosure.display.modular_picture import fixture_svg, fixtures_table, kit_svg

    name = html.escape(str(doc.get("part", "part")))
    if result.fixtures:
        summary = (
            f"{doc['count']} valid fixtures with closure; the best Q = "
            f"{result.fixtures[0].quality:.7f} ({html.escape(doc['status'])}: no valid fixture "
            f"outside the list below has a higher Q than its last)"
        )
    else:
        summary = "<span class='bad'>no valid fixture with closure</span>"
    parts = _head(name, summary)
    parts.append(f"<div class='views'>{_inline(kit_svg(result, 460))}</div>")
    if len(result.fixtures) > 1:
        small = "".join(_inline(fixture_svg(result, f, 230, f"#{n}  Q {f.quality:.6f}"))
                        for n, f in enumerate(result.fixtures[1:6], 2))  # fmt: skip
        parts.append(f"<div class='views'>{small}</div>")
    if result.fixtures:
        parts += ["<h2>Fixtures</h2>", fixtures_table(result, len(result.fixtures))]
        parts.append(
            "<p>turn: of the part on the plate (plate point = R(turn) part point + "
            "translation); hole (i, j): at (i d, j d); points in the part's coordinates.</p>"
        )
    facts = {
        "pitch": doc["pitch"],
        "pin radius": doc["pin_radius"],
        "margin": doc["margin"],
        "plate": "unbounded"
        if doc["plate"] is None
        else " x ".join(f"{x:g}" for x in doc["plate"]),
        "torque scale (lambda)": doc["torque_scale"],
    }
    facts.update({f"ruled out: {k}": v for k, v in doc["rejected"].items()})
    facts.update({f"enumeration: {k}": v for k, v in doc["stats"].items()})
    parts += ["<h2>Kit and enumeration</h2>", _values(facts)]
    return "\n".join(parts + _tail(doc, notes, command, version))


def index_html(rows: list[dict], reports: dict[str, str], command: str, version: str) -> str:
    """The index of a batch's reports: one line per part, linked to its report."""
    head = "<tr><th>part</th><th>status</th><th>Q</th><th>gap</th><th>edges</th></tr>"
    body = []
    for row in rows:
        link = reports.get(row["file"])
        name = html.escape(row["file"])
        cell = f"<a href='{html.escape(link)}'>{name}</a>" if link else name
        edges = ", ".join(str(row.get(f"c{k}_edge")) for k in range(1, 5) if row.get(f"c{k}_edge"))
        status = row.get("error") or row.get("status") or ""
        q = "" if row.get("quality") is None else f"{row['quality']:.7f}"
        gap = "" if row.get("gap") is None else f"{row['gap']:.1e}"
        body.append(
            f"<tr><td>{cell}</td><td>{html.escape(status)}</td><td>{q}</td><td>{gap}</td>"
            f"<td>{html.escape(edges)}</td></tr>"
        )
    return (
        "<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'><title>formclosure batch"
        f"</title><style>{STYLE}</style></head><body><h1>formclosure batch: {len(rows)} parts"
        f"</h1><table>{head}{''.join(body)}</table><footer><p>made by <code>"
        f"{html.escape(command)}</code></p><p>formclosure {html.escape(version)}</p></footer>"
        "</body></html>"
    )
