"""The readable report of ``mountopt evaluate``: what a mount engineer looks at first."""

from __future__ import annotations

from typing import Any

import numpy as np

_DOF_LABEL = {"x": "fore-aft x", "y": "lateral y", "z": "bounce z", "rx": "roll rx", "ry": "pitch ry", "rz": "yaw rz"}


def _mm(value: float | None) -> str:
    return f"{'nan':>8}" if value is None else f"{1e3 * value:+8.2f}"


def evaluation_text(name: str, summary: dict[str, Any], crank_axis: list[float]) -> str:
    """Render an evaluation summary (models.summary.evaluation_dict) as plain text.

    A rod's row shows its axial deflection alone: its other two local components lie along
    arbitrary completion axes and carry no force (models.evaluate counts rods axially only).
    The summary's plausibility warnings come first.
    """
    kinds, notes = summary["mount_kind"], summary["warnings"]
    out: list[str] = [f"mountopt evaluation: {name}", ""]
    if notes:
        out.extend(f"warning: {w}" for w in notes)
        out.append("")
    modes = summary["modes"]
    out.append("On-ground modes (chassis fixed), kinetic-energy distribution in %")
    header = "  mode   f [Hz]" + "".join(f"{d:>8}" for d in modes["dofs"]) + "   dominant"
    out.append(header)
    energy = np.array(modes["energy_fraction"])
    for r, f in enumerate(modes["frequencies_hz"]):
        row = "".join(f"{100 * energy[k, r]:8.1f}" for k in range(6))
        tag = "  <- bounce" if r == modes["bounce_mode"] else ""
        out.append(f"  {r + 1:>4} {f:8.2f}{row}   {_DOF_LABEL[modes['dominant_dof'][r]]}{tag}")
    out.append("")
    tra = summary["tra"]
    d = tra["direction"]
    out.append(
        f"Torque roll axis: direction [{d[0]:+.4f}, {d[1]:+.4f}, {d[2]:+.4f}], "
        f"{tra['angle_to_crank_deg']:.1f}° from the crank axis {crank_axis}"
    )
    out.append(f"  decoupling index {tra['index']:.4f} (0 = the TRA is a mode at f_TRA)")
    out.append("")
    out.append("Load cases (powertrain at its CG). Mount deflections in local axes u/v/w; a torque rod is")
    out.append("  stiff only along its axis: its row gives the axial deflection alone (– = no rod deflection)")
    names = {
        m: f"{m} (rod)" if kinds.get(m) == "rod" else m
        for case in summary["load_cases"].values()
        for m in case["mount_deflection_m"]
    }
    width = max([len("deflection [mm]"), *map(len, names.values())])
    for case, res in summary["load_cases"].items():
        t = 1e3 * np.array(res["translation_m"], dtype=float)
        rot = np.degrees(np.array(res["rotation_rad"], dtype=float))
        flag = "" if res["converged"] else "  NOT CONVERGED"
        if any(w.startswith(f"{case}: ") for w in notes):
            flag += "  IMPLAUSIBLE (see the warnings)"
        out.append(f"  {case}{flag}")
        out.append(f"    translation [mm]  x {t[0]:+7.2f}  y {t[1]:+7.2f}  z {t[2]:+7.2f}")
        out.append(f"    rotation   [deg]  x {rot[0]:+7.3f}  y {rot[1]:+7.3f}  z {rot[2]:+7.3f}")
        out.append(f"    {'deflection [mm]':<{width}}  {'u':>8}  {'v':>8}  {'w':>8}")
        for mount, defl in res["mount_deflection_m"].items():
            kind = kinds.get(mount, "rubber")
            if kind == "rod":
                cols, tag = f"{_mm(defl[0])}  {'–':>8}  {'–':>8}", "   axial"
            else:
                cols, tag = "  ".join(_mm(v) for v in defl), ("   global x/y/z" if kind == "path" else "")
            out.append(f"    {names[mount]:<{width}}  {cols}{tag}")
    out.append(
        f"  max mount deflection {1e3 * summary['max_mount_deflection_m']:.2f} mm (rods: axial), "
        f"max rotation {summary['max_rotation_deg']:.2f}°"
    )
    out.append("")
    idle = summary["idle"]
    resp = summary["response"]
    out.append(f"Idle response at {idle['rpm']:.0f} rpm (order 2, {2 * idle['rpm'] / 60:.1f} Hz)")
    for point, res in resp["points"].items():
        db = res["accel_db"]
        out.append(
            f"  {point:<10} ({res['body']}) accel dB re 1 m/s²:  x {db['x']:6.1f}  y {db['y']:6.1f}  z {db['z']:6.1f}"
        )
    sweep = resp["sweep"]
    peak = int(np.argmax(sweep["chassis_ke"]))
    out.append(
        f"  chassis kinetic energy RMS over {sweep['rpm'][0]:.0f}-{sweep['rpm'][-1]:.0f} rpm: "
        f"{resp['chassis_ke_rms']:.4g} J (peak {sweep['chassis_ke'][peak]:.4g} J at {sweep['rpm'][peak]:.0f} rpm)"
    )
    return "\n".join(out) + "\n"
