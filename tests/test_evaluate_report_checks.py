"""The evaluate report: a torque rod shows its axial deflection alone, and a working point far
outside the small-rotation model (or the force law's range) carries a warning naming the load
case and the value. Reference values are computed here from the result's own q and the system
file, not taken from the report."""

from __future__ import annotations

import json
import math
import re
import subprocess
import sys

import numpy as np
import pytest

from app.textreport import evaluation_text
from models.evaluate import (
    DEFLECTION_LIMIT_LMAX,
    ROTATION_LIMIT_DEG,
    evaluate,
    mount_kinds,
    plausibility_warnings,
    rotation_warning,
)
from models.layout import batch_from_spec
from models.summary import evaluation_dict
from models.system import parse_system

from .study_helpers import ROOT

EXAMPLE = ROOT / "examples" / "fwd-diesel-i4.json"
ROW = re.compile(r"^    (\S+)(?: \(rod\))?\s{2,}(\S+)\s+(\S+)\s+(\S+)(?:\s+(axial|global x/y/z))?$")


def example() -> dict:
    return json.loads(EXAMPLE.read_text())


def run(data: dict):
    spec = parse_system(data)
    batch = batch_from_spec(spec)
    ev = evaluate(batch)
    return spec, batch, ev, evaluation_dict(batch, ev)


def huge_torque() -> dict:
    data = example()
    data["load_cases"][2]["torque"] = 1e9
    return data


def axial_deflection(data: dict, q: np.ndarray, mount: dict) -> float:
    """The rod's axial deflection from the powertrain displacement q = [u, θ] at the CG, the
    chassis fixed: axis · (u + θ × (p − cg)) (docs/physics.md, Conventions and 1)."""
    axis = np.asarray(mount["axis"], dtype=float)
    r = np.asarray(mount["position"], dtype=float) - np.asarray(data["powertrain"]["cg"], dtype=float)
    return float(axis @ (q[:3] + np.cross(q[3:], r)) / np.linalg.norm(axis))


def report_rows(text: str) -> dict[tuple[str, str], list[str]]:
    """{(load case, mount): [col1, col2, col3, tag]} from the load-case tables of the report."""
    rows, case = {}, None
    section = text.split("Load cases", 1)[1].split("  max mount deflection", 1)[0]
    for line in section.splitlines():
        if line.startswith("  ") and not line.startswith("   "):
            case = line.strip().split("  ")[0]
        m = ROW.match(line)
        if m and case is not None and not line.startswith(("    translation", "    rotation", "    deflection")):
            rows[(case, m.group(1))] = [m.group(2), m.group(3), m.group(4), m.group(5) or ""]
    return rows


def test_rod_rows_show_the_axial_deflection_alone():
    data = example()
    _, batch, ev, summary = run(data)
    rods = [m for m in data["mounts"] if m["kind"] == "rod"]
    assert {m["name"] for m in rods} == {"LTR", "UTR"}
    text = evaluation_text("x", summary, [0.0, 1.0, 0.0])
    rows = report_rows(text)
    for c, case in enumerate(data["load_cases"]):
        q = ev.load_cases.q[0, c]
        for mount in rods:
            want = axial_deflection(data, q, mount)
            # The result's axial component is the deflection along the rod's axis ...
            assert summary["load_cases"][case["name"]]["mount_deflection_m"][mount["name"]][0] == pytest.approx(
                want, rel=1e-9, abs=1e-13
            )
            # ... and the report shows that value alone.
            assert rows[(case["name"], mount["name"])] == [f"{1e3 * want:+.2f}", "–", "–", "axial"]
        for mount in data["mounts"]:
            if mount["kind"] == "rubber":
                defl = summary["load_cases"][case["name"]]["mount_deflection_m"][mount["name"]]
                assert rows[(case["name"], mount["name"])] == [f"{1e3 * v:+.2f}" for v in defl] + [""]
    # The case of the report: LTR in full load reverse is -8.06 mm axially; its transverse
    # completion components (-12.65, +0.82 mm) are not printed.
    reverse = data["load_cases"][3]
    assert reverse["name"] == "full load reverse"
    ltr = axial_deflection(data, ev.load_cases.q[0, 3], data["mounts"][2])
    assert f"{1e3 * ltr:+.2f}" == "-8.06"
    transverse = 1e3 * np.asarray(summary["load_cases"]["full load reverse"]["mount_deflection_m"]["LTR"][1:])
    block = text.split("  full load reverse", 1)[1].split("\n  braking", 1)[0]
    assert all(f"{v:+.2f}" not in block for v in transverse) and "-12.65" not in block
    assert "rods: axial" in text and "axial deflection alone" in text


def test_the_summary_says_which_mounts_are_rods():
    data = example()
    data["effects"] = [
        {
            "type": "extra_path",
            "name": "EXH",
            "position": [-0.4, 0.1, 0.3],
            "k": [20000.0, 0.0, 0.0],
            "loss_angle_deg": 8.0,
        }
    ]
    _, batch, ev, summary = run(data)
    want = {"LHM": "rubber", "RHM": "rubber", "LTR": "rod", "UTR": "rod", "path:EXH": "path"}
    assert mount_kinds(batch) == want and summary["mount_kind"] == want
    assert summary["mount_deflection_axes"]["LTR"] == ["axial", None, None]
    assert summary["mount_deflection_axes"]["LHM"] == ["u", "v", "w"]
    rows = report_rows(evaluation_text("x", summary, [0.0, 1.0, 0.0]))
    defl = summary["load_cases"]["static"]["mount_deflection_m"]["path:EXH"]
    assert rows[("static", "path:EXH")] == [f"{1e3 * v:+.2f}" for v in defl] + ["global x/y/z"]


def test_a_huge_torque_warns_with_the_load_case_and_the_values():
    data = huge_torque()
    _, batch, ev, summary = run(data)
    case = "full load 1st gear"
    assert summary["load_cases"][case]["converged"]  # the solver says converged: only the check tells
    q = ev.load_cases.q[0, 2]
    rot = np.degrees(q[3:])
    angle = math.sqrt(float(np.sum(rot**2)))
    assert angle > 150.0 and abs(rot[1]) > 160.0  # far outside the small-rotation model
    # The largest deflection on the axes that count (rods axially only), against lmax.
    ratios = []
    for j, mount in enumerate(data["mounts"]):
        if mount["kind"] == "rod":
            l = axial_deflection(data, q, mount)
            ratios.append((abs(l) / mount["lmax"], mount["name"], "axial", l, mount["lmax"]))
        else:
            l = summary["load_cases"][case]["mount_deflection_m"][mount["name"]]
            ratios += [
                (abs(l[k]) / mount["lmax"][k], mount["name"], "uvw"[k], l[k], mount["lmax"][k]) for k in range(3)
            ]
    over = sorted(r for r in ratios if r[0] > DEFLECTION_LIMIT_LMAX)
    ratio, name, axis, value, lmax = over[-1]
    assert (name, axis) == ("LHM", "u") and value > 0.9
    warnings = plausibility_warnings(batch, ev)
    assert len(warnings) == 2, warnings
    assert warnings[0].startswith(f"{case}: powertrain rotation {angle:.1f}° (ry {rot[1]:+.1f}°) exceeds the 10° limit")
    assert warnings[1].startswith(
        f"{case}: {name} {axis} deflection {1e3 * value:+.1f} mm is {ratio:.3g}× its lmax {1e3 * lmax:.1f} mm"
    )
    assert warnings[1].endswith(f"; {len(over) - 1} more mount axes beyond 3·lmax")
    # The rods' transverse components (above 1 m here) are no deflections and are not counted.
    assert max(abs(v) for v in summary["load_cases"][case]["mount_deflection_m"]["LTR"][1:]) > 1.0
    # The summary carries them, and the report prints them and flags the case.
    assert summary["warnings"] == warnings
    text = evaluation_text("x", summary, [0.0, 1.0, 0.0])
    assert [l[len("warning: ") :] for l in text.splitlines() if l.startswith("warning: ")] == warnings
    assert f"  {case}  IMPLAUSIBLE (see the warnings)\n" in text


def test_the_shipped_example_has_no_warning():
    data = example()
    _, batch, ev, summary = run(data)
    # Not vacuous: computed here, the example is inside both limits (below 2°, 1.1·lmax).
    worst_angle = max(math.degrees(float(np.linalg.norm(q[3:]))) for q in [*ev.load_cases.q[0], ev.idle.q[0, 0]])
    assert 1.0 < worst_angle < ROTATION_LIMIT_DEG
    worst_ratio = 0.0
    for c in range(len(data["load_cases"])):
        for mount in data["mounts"]:
            if mount["kind"] == "rod":
                worst_ratio = max(
                    worst_ratio, abs(axial_deflection(data, ev.load_cases.q[0, c], mount)) / mount["lmax"]
                )
            else:
                l = ev.load_cases.deflection[0, c, [m["name"] for m in data["mounts"]].index(mount["name"])]
                worst_ratio = max(worst_ratio, float(np.max(np.abs(l) / np.asarray(mount["lmax"]))))
    assert 1.0 < worst_ratio < DEFLECTION_LIMIT_LMAX
    assert plausibility_warnings(batch, ev) == [] and summary["warnings"] == []
    text = evaluation_text("x", summary, [0.0, 1.0, 0.0])
    assert "warning" not in text and "IMPLAUSIBLE" not in text


def test_a_large_acceleration_warns_on_the_deflection_alone():
    data = example()
    data["load_cases"][6]["accel_g"] = [0.0, 0.0, 50.0]  # "bump" at 50 g: translation, little rotation
    _, batch, ev, summary = run(data)
    lhm_w = summary["load_cases"]["bump"]["mount_deflection_m"]["LHM"][2]
    lmax = data["mounts"][0]["lmax"][2]
    assert abs(lhm_w) / lmax > DEFLECTION_LIMIT_LMAX
    assert plausibility_warnings(batch, ev) == [
        f"bump: LHM w deflection {1e3 * lhm_w:+.1f} mm is {abs(lhm_w) / lmax:.3g}× its lmax "
        f"{1e3 * lmax:.1f} mm (plausible up to 3·lmax: the force law is extrapolated far "
        f"beyond its knee); 1 more mount axis beyond 3·lmax"
    ]


def test_the_rotation_limit_is_the_angle_of_the_rotation_vector():
    # 7.1° about x and y each: no component beyond 10°, but a 10.04° rotation.
    assert rotation_warning("c", np.radians([7.1, 7.1, 0.0])).startswith("c: powertrain rotation 10.0° (rx +7.1°)")
    assert rotation_warning("c", np.radians([7.0, 7.0, 0.0])) is None  # 9.90°
    assert rotation_warning("c", [float("nan")] * 3) is None


def test_the_cli_prints_the_axial_rod_row_and_the_warning(tmp_path):
    path = tmp_path / "torque.json"
    path.write_text(json.dumps(huge_torque()))
    out = subprocess.run(
        [sys.executable, "-m", "app.cli", "evaluate", str(path)], cwd=ROOT, capture_output=True, text=True, timeout=600
    )
    assert out.returncode == 0, out.stderr
    _, batch, ev, _ = run(huge_torque())
    assert f"warning: {plausibility_warnings(batch, ev)[0]}" in out.stdout
    data = example()
    want = axial_deflection(data, ev.load_cases.q[0, 3], data["mounts"][2])
    assert report_rows(out.stdout)[("full load reverse", "LTR")] == [f"{1e3 * want:+.2f}", "–", "–", "axial"]
