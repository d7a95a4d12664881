"""Outputs of a model-gap run: ``report.json``, the updated system and a self-contained
``report.html`` (inline SVG, no scripts from elsewhere) with before/after overlays per
channel."""

from __future__ import annotations

import html
import json
import math
import re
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


def _phase_deg(z: np.ndarray) -> list:
    return np.degrees(np.angle(z)).tolist()


def overlay_phasors(measurement, report: dict) -> dict:  # noqa: ANN001 (a Measurement)
    """The overlays of a finished run with their phases, for interactive charts.

    ``measurement``: the run's parsed :class:`.measurement.Measurement`; ``report``: its
    report (``report["updated_system"]`` is the nominal system plus the named effects).
    The two models are simulated again, as the workflow did, so the magnitudes equal
    ``report["overlays"]``. Returns ``{"format", "order", "rpm" (W,), "frequency_hz" (W,),
    "phase_reference": known|unknown, "channels": [...]}``; each channel has its name, what
    it measures (``quantity``, ``body``, ``location``, ``direction``, ``mount``, ``axis``),
    ``unit`` (m/s^2 or N), ``magnitude_only``, and ``measured``, ``before`` and ``after``,
    each ``{"magnitude" (W,), "phase_deg" (W,) or None}`` (``measured`` also ``noise`` (W,),
    the 1σ of each of the real and imaginary parts). Phases are in degrees in (−180, 180];
    with an unknown phase reference each model is turned by the common phase that fits the
    data best (:meth:`.residuals.Target.referred`); a magnitude-only channel has none.
    """
    from models.layout import batch_from_spec
    from models.system import parse_system

    from .residuals import Target

    target = Target(measurement)
    updated = parse_system(report["updated_system"])
    models = {
        "before": target.referred(target.simulate(batch_from_spec(measurement.system))),
        "after": target.referred(target.simulate(batch_from_spec(updated))),
    }
    magnitudes = {k: target.magnitude_model(m)[0] for k, m in models.items()}
    channels = []
    for c, ch in enumerate(measurement.channels):
        spec, mag = ch.spec, bool(target.mag[c])
        entry = {
            "channel": ch.name,
            "quantity": spec.quantity,
            "body": spec.body,
            "location": spec.location,
            "direction": spec.direction,
            "mount": spec.mount,
            "axis": spec.axis,
            "unit": "N" if spec.quantity == "mount_force" else "m/s^2",
            "magnitude_only": mag,
            "measured": {
                "magnitude": np.abs(target.data[c]).tolist(),
                "phase_deg": None if mag else _phase_deg(target.data[c]),
                "noise": target.sigma[c].tolist(),
            },
        }
        for key, model in models.items():
            entry[key] = {
                "magnitude": magnitudes[key][c].tolist(),
                "phase_deg": None if mag else _phase_deg(model[0, c]),
            }
        channels.append(entry)
    return {
        "format": "mountopt.gap-overlays/1",
        "order": 2,
        "rpm": measurement.rpm.tolist(),
        "frequency_hz": measurement.frequency_hz.tolist(),
        "phase_reference": "unknown" if measurement.phase_unknown else "known",
        "channels": channels,
    }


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
    colour = {
        "effect": "#2a7",
        "none": "#555",
        "weak": "#678",
        "ambiguous": "#d90",
        "partial": "#b70",
        "unexplained": "#c33",
    }[v]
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
        f"<p class='verdict'>{_e(verdict_sentence(rep))}</p><p>Verdict: <b>{_e(v)}</b></p>",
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
            f"<p>{'Partial' if v == 'partial' else 'Left after the effects'}: the first effect removes {_num(100 * rep['first_effect_removed'], 3)} % of the excess χ²; "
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


# ---- the verdict in words: report.html leads with it, and the viewer shows it (GET /api/gap/{id}
# gives it as verdict_sentence); units as app/web/js/units.js GAP_PARAMETERS.

#: The display units of the quantities the sentences name: (unit, factor from SI).
_SENTENCE_UNITS = {
    "reference_hz": ("Hz", 1.0),
    "resonance_hz": ("Hz", 1.0),
    "frequency_hz": ("Hz", 1.0),
    "loss_angle_delta_deg": ("°", 1.0),
    "gas_phase_delta_deg": ("°", 1.0),
    "min_stiffness": ("N/mm", 1e-3),
    "k": ("N/mm", 1e-3),
    "damping_ratio": ("%", 100.0),
    "extra_force_ratio": ("%", 100.0),
}
_ALONG = {"all": "in every direction", "axial": "along its axis"}


def display_number(x: float, digits: int = 3) -> str:
    """units.js fmt: `digits` significant figures (more for a large number), exponential
    below 1e-3 and from 1e5."""
    a = abs(x)
    if a != 0 and (a >= 1e5 or a < 1e-3):
        mant, exp = f"{x:.{digits - 1}e}".split("e")
        return f"{mant}e{int(exp):+d}"
    n = max(digits, math.ceil(math.log10(a + 1e-300)) + 1)
    text = f"{x:.{n}g}"
    return text


def _quantity(name: str, value: float, digits: int = 3) -> str:
    unit, scale = _SENTENCE_UNITS[name]
    v = value * scale
    return f"{'0' if abs(v) < 1e-12 else display_number(v, digits)} {unit}"


def _along(axis) -> str:
    return _ALONG.get(axis, f"along {axis}") if axis else ""


def _names(items: list[str]) -> str:
    return "".join(items) if len(items) <= 1 else f"{', '.join(items[:-1])} and {items[-1]}"


def _change(ratio: float, more: str = "higher", less: str = "lower") -> str:
    pct = (ratio - 1) * 100
    if abs(pct) < 0.05:
        return "as modelled"
    return f"{display_number(abs(pct), 2)} % {more if pct > 0 else less} than modelled"


def _band(rep: dict):
    labels = ((rep.get("before") or {}).get("table") or {}).get("band_labels") or []
    nums = [float(x) for x in re.findall(r"[\d.]+", " ".join(labels))]
    return (min(nums), max(nums)) if nums else None


def _capital(text: str) -> str:
    return text[:1].upper() + text[1:]


def effect_name(eff: dict) -> str:
    """The effect as a noun phrase ("a compliant bracket behind LHM")."""
    who = _names(eff["mounts"]) if eff.get("mounts") else eff.get("mount") or ""
    t = eff["type"]
    return {
        "mount_stiffness_scale": f"{who}'s stiffness {_along(eff.get('axis'))}".strip(),
        "frequency_stiffening": f"{who}'s stiffness rising with frequency",
        "damping": f"{who}'s damping",
        "hydraulic_mount": f"a hydromount at {who} {_along(eff.get('axis'))}".strip(),
        "bracket_compliance": f"a compliant bracket behind {who}",
        "body_mode": "a flexible body mode",
        "powertrain_inertia": "the powertrain's inertia",
        "excitation": "an extra order-2 force" if eff.get("variant") == "force" else "the gas torque",
        "extra_path": "an extra path from the powertrain to the body",
    }.get(t, eff.get("label") or t)


def effect_sentence(eff: dict, rep: dict | None = None) -> str:
    """One effect in words, no full stop ("LHM's stiffness along w is 30 % higher than modelled")."""
    rep = rep or {}
    params = eff.get("parameters") or {}
    value = lambda n: params[n]["value"] if n in params else None
    identified = lambda n: n in params and params[n].get("identified", True) is not False
    group = bool(eff.get("mounts"))
    who = _names(eff["mounts"]) if group else eff.get("mount") or ""
    m = eff.get("main") or {}
    mv: float = float("nan") if m.get("value") is None else float(m["value"])
    t = eff["type"]
    axis_of = lambda name: "xyz"[int(name[-2])] if name and name.endswith("]") else ""
    if t == "mount_stiffness_scale":
        law = ""
        if eff.get("variant") == "force law" or (eff.get("effect") or {}).get("static"):
            law = f" in its whole force law (a {'harder' if mv > 1 else 'softer'} rubber)"
        along = _along(eff.get("axis"))
        if group:
            return f"{who} share a stiffness {along} {_change(mv)}{law}"
        return f"{who}'s stiffness {along} is {_change(mv)}{law}"
    if t == "frequency_stiffening":
        b = _band(rep)
        rises = "rises" if mv >= 1 else "falls"
        head = f"{who} share a dynamic stiffness that {rises}" if group else f"{who}'s dynamic stiffness {rises}"
        text = f"{head} with frequency: {display_number(abs(mv - 1) * 100, 2)} % {'more' if mv >= 1 else 'less'}" + (
            f" at {display_number(b[1], 3)} Hz than at {display_number(b[0], 3)} Hz" if b else " over the measured band"
        )
        scale, reference_hz = value("scale"), value("reference_hz")
        if scale is not None and b:
            text += f", and at {display_number((b[0] + b[1]) / 2, 3)} Hz it is {_change(scale)}"
        elif reference_hz is not None:
            text += f"; it is as modelled at {_quantity('reference_hz', reference_hz)}"
        return text
    if t == "damping":
        if m.get("name") == "reference_hz":
            return (
                f"{who}'s damping is viscous: its loss grows with frequency and equals the modelled one at "
                f"{_quantity('reference_hz', mv)}"
            )
        by = (
            "as modelled"
            if abs(mv) < 0.005
            else f"{_quantity('loss_angle_delta_deg', abs(mv), 2)} {'higher' if mv > 0 else 'lower'} than modelled"
        )
        return f"{who} share a loss angle {by}" if group else f"{who}'s loss angle is {by}"
    if t == "hydraulic_mount":
        return (
            f"{who} behaves as a hydromount {_along(eff.get('axis'))} with its fluid resonance at "
            f"{_quantity('resonance_hz', mv)}"
        ).replace("  ", " ")
    if t == "bracket_compliance":
        return f"{who} sits on a compliant bracket of {_quantity('min_stiffness', mv)}" + (
            "" if "stiffness" in params else " along its softest axis"
        )
    if t == "body_mode":
        z = value("damping_ratio")
        return f"the body has a flexible mode at {_quantity('frequency_hz', mv)}" + (
            f" with {_quantity('damping_ratio', z, 2)} damping" if z is not None and identified("damping_ratio") else ""
        )
    if t == "powertrain_inertia":
        ms = value("mass_scale")
        mass = (
            f", and its mass {_change(ms)}"
            if ms is not None and identified("mass_scale") and abs(ms - 1) >= 0.01
            else ""
        )
        if "inertia_scale" in params:
            return f"the powertrain's moments of inertia are {_change(mv)}{mass}"
        return f"one of the powertrain's principal moments of inertia is {_change(mv)}{mass}"
    if t == "excitation":
        if (m.get("name") or "").startswith("extra_force_ratio"):
            return (
                f"an extra order-2 force along {axis_of(m['name'])} acts on the powertrain, "
                f"{_quantity('extra_force_ratio', abs(mv), 2)} of the modelled one"
            )
        ph = value("gas_phase_delta_deg")
        shifted = ph is not None and identified("gas_phase_delta_deg") and abs(ph) >= 1
        return f"the gas torque is {_change(mv)}" + (
            f", its phase shifted by {_quantity('gas_phase_delta_deg', ph, 2)}" if ph is not None and shifted else ""
        )
    if t == "extra_path":
        pos = [value(f"position[{i}]") for i in range(3)]
        at = ""
        if all(x is not None for x in pos):
            mm = [1e3 * float(x) for x in pos if x is not None]
            at = " at (" + ", ".join("0" if abs(x) < 1e-12 else display_number(x, 3) for x in mm) + ") mm"
        return (
            f"an extra path (a hose, hanger or cable) of {_quantity('k', mv)} along {axis_of(m.get('name'))} "
            f"connects the powertrain to the body{at}"
        )
    return f"{eff.get('label')}: {m.get('name')} {display_number(mv, 3)}"


def _where_words(w) -> str:
    if not w:
        return ""
    parts = []
    if w.get("channels"):
        ch = w["channels"]
        parts.append(f"channel{'s' if len(ch) > 1 else ''} {', '.join(ch[:3])}")
    if w.get("bands"):
        parts.append(" and ".join(b.replace("-", "–", 1) for b in w["bands"][:2]))
    if w.get("side"):
        parts.append(f"the {w['side']} side")
    if w.get("mount"):
        parts.append(f"around {w['mount']}")
    return "; ".join(parts)


def verdict_sentence(rep: dict) -> str:
    """The verdict as sentences, in words and display units (the viewer says the same)."""
    effects = rep.get("effects") or []
    said = [_capital(effect_sentence(e, rep)) for e in effects]
    v = rep["verdict"]
    if v == "none":
        return "The model agrees with the measurement within its noise: no effect is missing."
    if v == "effect":
        if len(said) > 1:
            return f"{said[0]}. With it: {'; '.join(s[:1].lower() + s[1:] for s in said[1:])}."
        return f"{said[0]}."
    if v == "partial":
        more = f" With it: {'; '.join(said[1:])}." if len(said) > 1 else ""
        rest = _where_words((rep.get("remaining") or {}).get("where"))
        return (
            f"{said[0]}. This explains most of the misfit ({display_number(100 * rep['first_effect_removed'], 3)} %).{more}"
            f" The rest{f' is in {rest}' if rest else ' is not explained'}."
        )
    if v == "weak":
        rivals = [
            effect_sentence(x, rep) if x.get("type") else x["label"] for x in (rep.get("ambiguous_with") or [])[1:]
        ]
        more = f" With it: {'; '.join(s[:1].lower() + s[1:] for s in said[1:])}." if len(said) > 1 else ""
        rest = _where_words((rep.get("remaining") or {}).get("where"))
        return (
            f"The model is close to the measurement: its gap is "
            f"{display_number(rep['before']['gap_sigma'], 2)} standard deviations of the noise. "
            f"It looks most like this: {effect_sentence(effects[0], rep)}"
            + (f" (or: {'; or: '.join(rivals)})" if rivals else "")
            + f".{more}"
            + (f" Structure remains in {rest}." if rest else "")
            + " A gap this small cannot tell it from an effect outside the library: less noise or more channels would"
            + (", as would the measurements below." if rep.get("discriminating_measurements") else ".")
        )
    if v == "ambiguous":
        # ambiguous_with leads with the first effect fitted alone: the rivals follow it
        rivals = [
            effect_sentence(x, rep) if x.get("type") else x["label"] for x in (rep.get("ambiguous_with") or [])[1:]
        ]
        return f"The data cannot tell apart: {effect_sentence(effects[0], rep)}; or {'; or '.join(rivals)}." + (
            " The measurements below would." if rep.get("discriminating_measurements") else ""
        )
    if v == "unexplained":
        u = rep.get("unexplained") or {}
        where = _where_words(u.get("where"))
        return (
            f"No effect of the library explains the gap{': ' + u['reason'] if u.get('reason') else ''}."
            + (f" The misfit is largest in {where}." if where else "")
            + (f" The closest library effect would say: {effect_sentence(effects[0], rep)}." if said else "")
        )
    return f"Verdict: {v}."
