"""Presentation helpers for ride results (CLI and API): tables, decimation, JSON safety."""

from __future__ import annotations

import math

import numpy as np

RMS_KEYS = ("awb", "awphi", "awteta", "ab", "aphi", "ateta")


def json_safe(obj):
    """Replace NaN/inf by None recursively (JSON has no NaN)."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_safe(v) for v in obj]
    if isinstance(obj, np.generic):
        return json_safe(obj.item())
    return obj


def decimate_series(block: dict, max_points: int) -> dict:
    """Keep every k-th sample of every list in ``block`` so none exceeds ``max_points``."""
    n = max((len(v) for v in block.values() if isinstance(v, list)), default=0)
    step = max(1, math.ceil(n / max_points))
    return {k: (v[::step] if isinstance(v, list) else v) for k, v in block.items()}


def for_display(result: dict, psd_points: int = 500, time_points: int = 2000) -> dict:
    """Copy of a run result with PSDs and time histories decimated, and a ``table``: one
    row per case (full vehicle: weighted r.m.s.; quarter car: first-mode peak per amplitude)."""
    out = dict(result)
    if result.get("model") == "quarter_car":
        out["table"] = [
            {
                "case": c["name"],
                **{
                    f"alpha={r['amplitude_m']:g} m": {
                        "first_mode_omega_rad_s": (r["first_mode"] or {}).get("omega_rad_s"),
                        "first_mode_x_s_max_m": (r["first_mode"] or {}).get("x_s_max_m"),
                        "reduction_pct": r["first_mode_reduction_pct"],
                    }
                    for r in c["by_amplitude"]
                },
            }
            for c in result["cases"]
        ]
        return json_safe(out)
    cases = []
    for c in result["cases"]:
        c = dict(c)
        if "psd" in c:
            c["psd"] = decimate_series(c["psd"], psd_points)
        if "time" in c:
            c["time"] = decimate_series(c["time"], time_points)
        cases.append(c)
    out["cases"] = cases
    out["table"] = [{"case": c["name"], **{k: c["rms"].get(k) for k in RMS_KEYS}} for c in cases]
    return json_safe(out)


def table_text(result: dict) -> str:
    """Plain-text table, cases side by side (one column per case), or one row per case where
    side by side would be wider than :data:`MAX_TABLE_WIDTH`."""
    disp = for_display(result)
    rows = disp["table"]
    if result.get("model") == "quarter_car":
        lines = ["first-mode peak of max chassis displacement (omega rad/s, x_s mm, reduction vs first case %)"]
        keys = [k for k in rows[0] if k != "case"]
        head = ["amplitude"] + [r["case"] for r in rows]
        body = []
        for k in keys:
            cells = []
            for r in rows:
                v = r[k]
                if v["first_mode_x_s_max_m"] is None:
                    cells.append("-")
                else:
                    cells.append(
                        f"{v['first_mode_omega_rad_s']:.1f} / {1e3 * v['first_mode_x_s_max_m']:.4f} / "
                        f"{v['reduction_pct']:.1f}"
                    )
            body.append([k] + cells)
    else:
        lines = ["weighted r.m.s. (awb m/s^2 Wk; awphi, awteta rad/s^2 We; a* unweighted)"]
        head = ["measure"] + [r["case"] for r in rows]
        body = [[k] + ["-" if r[k] is None else f"{r[k]:.4g}" for r in rows] for k in RMS_KEYS]
        if len(_aligned(head, body)[0]) > MAX_TABLE_WIDTH:  # many cases: one row each instead
            head, body = ["case", *RMS_KEYS], [[r["case"]] + [row[i + 1] for row in body] for i, r in enumerate(rows)]
    return "\n".join(lines + _aligned(head, body)) + "\n"


MAX_TABLE_WIDTH = 100  #: characters; a wider side-by-side table wraps into noise on a terminal


def _aligned(head: list, body: list[list]) -> list[str]:
    widths = [max(len(str(x[i])) for x in [head] + body) for i in range(len(head))]
    fmt = lambda row: "  ".join(str(x).ljust(w) for x, w in zip(row, widths)).rstrip()  # noqa: E731
    return [fmt(head), fmt(["-" * w for w in widths])] + [fmt(r) for r in body]
