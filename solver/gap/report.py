"""Outputs of a model-gap run: ``report.json``, the updated system and a self-contained
``report.html`` (inline SVG, no scripts from elsewhere) with before/after overlays per
channel."""

from __future__ import annotations

import html
import json
import math
from pathlib import Path

import numpy as np

from .deformation import DEFORMATION_ALPHA

UPDATED_SYSTEM = "system-updated.json"


def _finite(obj):
    if isinstance(obj, np.bool_):
        return bool(obj)
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        obj = float(obj)
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_finite(v) for v in obj]
    return obj


def json_text(report: dict) -> str:
    return json.dumps(_finite(report), indent=1, allow_nan=False)


def write_outputs(report: dict, out_dir: str | Path) -> dict[str, Path]:
    """Write report.json, system-updated.json and report.html into out_dir."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = {"report": out / "report.json", "system": out / UPDATED_SYSTEM, "html": out / "report.html"}
    paths["report"].write_text(json_text(report))
    paths["system"].write_text(json.dumps(report["updated_system"], indent=1))
    paths["html"].write_text(render_html(report))
    return paths


def _e(x) -> str:
    return html.escape(str(x), quote=True)


def _num(x, digits=4) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "–"
    return f"{x:.{digits}g}"


def overlay_svg(ov: dict, width: int = 360, height: int = 170) -> str:
    """|measured| (dots with ±2σ bars), model before (dashed) and after (solid) vs rpm."""
    rpm = ov["rpm"]
    series = [ov["measured"], ov["before"], ov["after"]]
    ymax = max(max(s) for s in series) * 1.08 or 1.0
    x0, x1, y0, y1 = 46, width - 8, height - 24, 10
    sx = lambda r: x0 + (r - rpm[0]) / ((rpm[-1] - rpm[0]) or 1) * (x1 - x0)
    sy = lambda v: y0 - min(max(v / ymax, 0), 1.05) * (y0 - y1)
    path = lambda ys: "M" + " L".join(f"{sx(r):.1f},{sy(v):.1f}" for r, v in zip(rpm, ys))
    parts = [
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}" viewBox="0 0 {width} {height}" '
        f'role="img" aria-label="{_e(ov["channel"])}">',
        f'<rect x="{x0}" y="{y1}" width="{x1 - x0}" height="{y0 - y1}" fill="#fff" stroke="#bbb"/>',
    ]
    for k in range(5):
        v = ymax * k / 4
        parts.append(
            f'<text x="{x0 - 4}" y="{sy(v) + 3:.1f}" font-size="9" text-anchor="end" fill="#555">{v:.3g}</text>'
        )
    for r in (rpm[0], (rpm[0] + rpm[-1]) / 2, rpm[-1]):
        parts.append(
            f'<text x="{sx(r):.1f}" y="{height - 10}" font-size="9" text-anchor="middle" fill="#555">{r:.0f}</text>'
        )
    parts.append(f'<text x="{x1}" y="{height - 1}" font-size="9" text-anchor="end" fill="#555">rpm</text>')
    for r, v, s in zip(rpm, ov["measured"], ov["noise"]):
        parts.append(
            f'<line x1="{sx(r):.1f}" x2="{sx(r):.1f}" y1="{sy(v - 2 * s):.1f}" y2="{sy(v + 2 * s):.1f}" stroke="#999" stroke-width="0.6"/>'
        )
        parts.append(f'<circle cx="{sx(r):.1f}" cy="{sy(v):.1f}" r="1.6" fill="#222"/>')
    parts.append(
        f'<path d="{path(ov["before"])}" fill="none" stroke="#d62728" stroke-width="1.4" stroke-dasharray="4 3"/>'
    )
    parts.append(f'<path d="{path(ov["after"])}" fill="none" stroke="#1f77b4" stroke-width="1.6"/>')
    parts.append(
        f'<text x="{x0 + 4}" y="{y1 + 11}" font-size="10" font-weight="bold">{_e(ov["channel"])} [{_e(ov["unit"])}]'
        f"{' (magnitude only)' if ov.get('magnitude_only') else ''}</text>"
    )
    parts.append("</svg>")
    return "".join(parts)


def _effect_table(eff: dict) -> str:
    rows = "".join(
        f"<tr><td>{_e(k)}</td><td>{_num(v['value'], 5)}</td><td>± {_num(v['std'], 2)}</td>"
        f"<td>{_e(v.get('unit', ''))}</td><td>{'' if v.get('identified', True) else 'not identified (1σ ≥ |value|)'}</td></tr>"
        for k, v in eff["parameters"].items()
    )
    m = eff["main"]
    note = ""
    test = eff.get("deformation")
    if test is not None and test["p_value"] > DEFORMATION_ALPHA:
        note = (
            f"<p>Note: the fitted mode does not deform the chassis significantly at the measured points "
            f"(non-rigid part: χ² {_num(test['statistic'], 3)} on {test['dof']} degrees of freedom, p = "
            f"{_num(test['p_value'], 2)}; {test['rigid_share']:.0%} of the shape is a rigid motion). It may be a "
            f"resonator on the rigid body (an absorber, say), which the library does not have, rather than a "
            f"flexible chassis mode.</p>"
        )
    return note + (
        f"<p><b>{_e(eff['label'])}</b>: ΔBIC {_num(eff['dbic'], 5)}; main parameter {_e(m['name'])} = "
        f"{_num(m['value'], 5)} ± {_num(m['std'], 2)}</p><table><tr><th>parameter</th><th>value</th><th>1σ</th><th>unit</th><th></th></tr>{rows}</table>"
    )


def render_html(rep: dict) -> str:
    v = rep["verdict"]
    colour = {"effect": "#2a7", "none": "#555", "ambiguous": "#d90", "partial": "#b70", "unexplained": "#c33"}[v]
    b, a = rep["before"], rep["after"]
    out = [
        "<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'><title>model gap: ",
        _e(rep["measurement"]),
        "</title><style>body{font-family:system-ui,sans-serif;margin:1.5em;max-width:1200px}table{border-collapse:collapse;"
        "margin:.5em 0}td,th{border:1px solid #ccc;padding:2px 6px;font-size:13px;text-align:right}th{background:#f3f3f3}"
        "td:first-child{text-align:left}.grid{display:flex;flex-wrap:wrap;gap:6px}.verdict{font-size:1.4em;color:",
        colour,
        "}.bad{background:#fdd}.ok{background:#dfd}</style></head><body>",
        f"<h1>Model gap: {_e(rep['measurement'])}</h1><p>System {_e(rep['system'])} ({_e(rep['system_source'])}); "
        f"{rep['n_channels']} channels × {rep['n_rpm']} rpm, {rep['n_residuals']} residuals. ΔBIC threshold "
        f"{_num(rep['threshold_dbic'])}, ambiguity margin {_num(rep['ambiguity_margin'])}. Run time {rep['elapsed_s']:.1f} s.</p>",
        f"<p class='verdict'>Verdict: <b>{_e(v)}</b></p>",
    ]
    for eff in rep["effects"]:
        out.append(_effect_table(eff))
    if rep["ambiguous_with"]:
        out.append(
            "<p>Explanations that the data do not tell apart:</p><ul>"
            + "".join(f"<li>{_e(x['label'])} (ΔBIC {_num(x['dbic'], 5)})</li>" for x in rep["ambiguous_with"])
            + "</ul>"
        )
    for d in rep.get("discriminating_measurements") or []:
        out.append(
            f"<p>To tell the first from {_e(d['rival'])}, measure:</p><ul>"
            + "".join(
                f"<li>{_e(x['channel'])}{' (measured)' if x['measured'] else ''}: {_num(x['separation_sigma'], 3)} σ apart"
                + (f", rpm {_num(x['rpm_range'][0])}–{_num(x['rpm_range'][1])}" if x["rpm_range"] else "")
                + "</li>"
                for x in d["in_sweep"] + d["extended"][:1]
            )
            + "</ul>"
        )
    if rep.get("remaining"):
        u = rep["remaining"]
        out.append(
            f"<p>Partial: the first effect removes {_num(100 * rep['first_effect_removed'], 3)} % of the excess χ²; "
            f"structure remains. Reduced χ² {_num(u['reduced_chi2'])}, runs z {_num(u['runs_z'], 3)}. "
            f"Where: channels {_e(', '.join(u['where']['channels']) or '–')}; bands {_e(', '.join(u['where']['bands']) or '–')}; "
            f"side {_e(u['where']['side'])}; mount {_e(u['where']['mount'])}.</p>"
        )
    if rep["unexplained"]:
        u = rep["unexplained"]
        out.append(
            f"<p>Unexplained: {_e(u['reason'])}. Reduced χ² {_num(u['reduced_chi2'])}, runs z {_num(u['runs_z'], 3)}. "
            f"Where: channels {_e(', '.join(u['where']['channels']) or '–')}; bands {_e(', '.join(u['where']['bands']) or '–')}; "
            f"side {_e(u['where']['side'])}; mount {_e(u['where']['mount'])}; channels with a smooth trend "
            f"{_e(', '.join(u['structured_channels']) or '–')}.</p>"
        )
    if rep["runner_ups"]:
        out.append(
            "<h2>Runner-ups</h2><table><tr><th>candidate</th><th>ΔBIC</th><th>χ²</th></tr>"
            + "".join(
                f"<tr><td>{_e(x['label'])}</td><td>{_num(x['dbic'], 5)}</td><td>{_num(x['chi2'], 6)}</td></tr>"
                for x in rep["runner_ups"]
            )
            + "</table>"
        )
    out.append(
        f"<h2>Gap before and after</h2><p>Reduced χ²: {_num(b['reduced_chi2'])} → {_num(a['reduced_chi2'])} "
        f"(consistent with the noise within {_num(a['consistent_band'][0])}–{_num(a['consistent_band'][1])}: "
        f"{'yes' if a['consistent'] else 'no'}).</p>"
    )
    loc = b["localisation"]
    out.append("<h3>Where the gap was</h3><table><tr><th>group</th><th>χ²/dof before</th><th>after</th></tr>")
    for kind in ("sides", "mounts", "bands"):
        for k, s in loc[kind].items():
            s1 = a["localisation"][kind][k]
            out.append(
                f"<tr><td>{_e(kind[:-1])}: {_e(k)}</td><td>{_num(s['chi2_per_dof'])}</td><td>{_num(s1['chi2_per_dof'])}</td></tr>"
            )
    out.append("</table>")
    labels = b["table"]["band_labels"]
    head = "".join(f"<th colspan=2>{_e(l)}</th>" for l in labels)
    out.append(
        f"<h3>Per channel and band: χ²/dof and RMS dB error, before → after</h3><table><tr><th>channel</th><th colspan=2>all</th>{head}</tr>"
    )
    for r0, r1 in zip(b["table"]["channels"], a["table"]["channels"]):
        cells = [(r0["chi2_per_dof"], r1["chi2_per_dof"], r0["db_error"], r1["db_error"])]
        cells += [
            (
                r0["bands"][l]["chi2_per_dof"],
                r1["bands"][l]["chi2_per_dof"],
                r0["bands"][l]["db_error"],
                r1["bands"][l]["db_error"],
            )
            for l in labels
        ]
        # a stored report has null for a non-finite figure: not 'ok'
        tds = "".join(
            f"<td class='{'ok' if c1 is not None and c1 <= 2 else 'bad'}'>{_num(c0, 3)} → {_num(c1, 3)}</td><td>{_num(d0, 2)} → {_num(d1, 2)} dB</td>"
            for c0, c1, d0, d1 in cells
        )
        out.append(f"<tr><td>{_e(r0['channel'])}</td>{tds}</tr>")
    out.append("</table>")
    if rep["in_situ_stiffness"]:
        out.append(
            "<h3>In-situ mount stiffness (force / relative displacement)</h3><table><tr><th>mount</th><th>axis</th>"
            "<th>|k| measured / model</th><th>loss angle difference, deg</th><th>reliable</th></tr>"
        )
        for s in rep["in_situ_stiffness"]:
            out.append(
                f"<tr><td>{_e(s['mount'])}</td><td>{_e(s['axis'])}</td><td>{_num(s['magnitude_ratio'])} ± {_num(s['magnitude_ratio_std'], 2)}</td>"
                f"<td>{_num(s['loss_angle_difference_deg'], 3)} ± {_num(s['loss_angle_difference_std_deg'], 2)}</td><td>{'yes' if s['reliable'] else 'no'}</td></tr>"
            )
        out.append("</table>")
    out.append(
        "<h2>Overlays</h2><p>Dots: |measured| with ±2σ; dashed red: model before; blue: model after.</p><div class='grid'>"
    )
    out.extend(overlay_svg(ov) for ov in rep["overlays"])
    out.append("</div></body></html>")
    return "".join(out)
