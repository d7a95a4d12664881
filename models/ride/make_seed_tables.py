"""Regenerate the seed-comparison tables of docs/seeds.md.

Functions take scenario dicts (no I/O); ``python -m models.ride.make_seed_tables [EXAMPLES_DIR]``
reads ``examples/ride-seed00*.json`` and prints the Markdown tables.
"""

from __future__ import annotations

import copy
import json
import sys
import time
from pathlib import Path

from .full_vehicle import run_scenario

#: Seed 001 Table 3 (class B, 5th gear): rpm -> (REM, HEM) for awb, awphi, awteta.
SEED001_TABLE3 = {
    960: ((0.2447, 0.2131), (0.2598, 0.2549), (0.3130, 0.2682)),
    1186: ((0.2503, 0.2218), (0.2866, 0.2717), (0.3441, 0.2907)),
    1420: ((0.3169, 0.2766), (0.3285, 0.3208), (0.4261, 0.3677)),
    1650: ((0.3611, 0.3440), (0.3878, 0.3751), (0.4914, 0.4229)),
    1890: ((0.4246, 0.4055), (0.4163, 0.4125), (0.5139, 0.4564)),
    2120: ((0.4955, 0.4559), (0.4406, 0.4342), (0.5327, 0.4634)),
    2350: ((0.5487, 0.5028), (0.4674, 0.4628), (0.5401, 0.4698)),
    2580: ((0.5807, 0.5358), (0.4915, 0.4838), (0.5329, 0.4712)),
}
#: Seed 001 text, 1400 rpm class B: REM and HEM awb, awphi, awteta.
SEED001_1400 = {"REM": (0.3158, 0.3244, 0.4197), "HEM": (0.2916, 0.2627, 0.3845)}
#: Seed 002 Fig. 4 text: decrease (%) at 1 x and at 2.5 x c_en, per case, for awz, awphi, awtheta.
SEED002_PERCENT = {
    "case1": ((3.1, 11.6), (3.9, 7.5), (6.8, 14.8)),
    "case2": ((2.6, 5.4), (5.0, 10.5), (5.9, 12.5)),
    "case3": ((4.5, 9.5), (16.7, 27.3), (9.1, 20.0)),
}
KEYS = ("awb", "awphi", "awteta")


def _pct(rem, hem):
    return 100.0 * (rem - hem) / rem


def seed001_rem_vs_hem(sc: dict) -> str:
    res = {c["name"].split()[0]: c for c in run_scenario(sc)["cases"]}
    lines = [
        "| measure | paper REM | paper HEM | paper % | mountopt REM | mountopt HEM | mountopt % |",
        "|---|---|---|---|---|---|---|",
    ]
    for j, k in enumerate(KEYS):
        pr, ph = SEED001_1400["REM"][j], SEED001_1400["HEM"][j]
        mr, mh = res["REM"]["rms"][k], res["HEM"]["rms"][k]
        lines.append(f"| {k} | {pr:.4f} | {ph:.4f} | {_pct(pr, ph):.2f} | {mr:.4f} | {mh:.4f} | {_pct(mr, mh):.2f} |")
    return "\n".join(lines)


def seed001_speed_table(sc: dict) -> str:
    cases = run_scenario(sc)["cases"]
    by: dict[int, dict[str, dict]] = {}
    for c in cases:
        by.setdefault(int(c["rpm"]), {})[c["name"].split()[0]] = c
    head = "| rpm / km/h | HEM mode |" + "".join(
        f" {k} paper REM | {k} paper HEM | paper % | {k} REM | {k} HEM | % |" for k in KEYS
    )
    lines = [head, "|" + "---|" * (2 + 6 * len(KEYS))]
    for rpm, (paper) in SEED001_TABLE3.items():
        r, h = by[rpm]["REM"], by[rpm]["HEM"]
        row = f"| {rpm} / {r['speed_kmh']:.0f} | {h['hydraulic_mode']} |"
        for j, k in enumerate(KEYS):
            pr, ph = paper[j]
            mr, mh = r["rms"][k], h["rms"][k]
            row += f" {pr:.4f} | {ph:.4f} | {_pct(pr, ph):.1f} | {mr:.4f} | {mh:.4f} | {_pct(mr, mh):.1f} |"
        lines.append(row)
    return "\n".join(lines)


def seed002_damping(sc: dict, order: int = 2) -> str:
    sc = copy.deepcopy(sc)
    sc["engine_excitation"]["order"] = order
    cases = run_scenario(sc)["cases"]
    groups: dict[str, list] = {}
    for c in cases:
        case, fac = c["name"].split()
        groups.setdefault(case, []).append((fac.split("=")[1], c))
    lines = [
        "| case | c_h | awb (m/s^2) | awphi (rad/s^2) | awteta (rad/s^2) | awb % | awphi % | awteta % | paper % (1x - 2.5x) awz / awphi / awtheta |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for case, rows in groups.items():
        ref = rows[0][1]["rms"]
        for fac, c in rows:
            m = c["rms"]
            pct = [_pct(ref[k], m[k]) for k in KEYS]
            paper = ""
            if fac.startswith("1.0"):
                paper = " / ".join(f"{a}" for a, _ in SEED002_PERCENT[case])
            if fac.startswith("2.5"):
                paper = " / ".join(f"{b}" for _, b in SEED002_PERCENT[case])
            lines.append(
                f"| {case} | {fac} | {m['awb']:.4g} | {m['awphi']:.4g} | {m['awteta']:.4g} | "
                f"{pct[0]:.1f} | {pct[1]:.1f} | {pct[2]:.1f} | {paper} |"
            )
    return "\n".join(lines)


def seed000_quarter_car(sc: dict) -> str:
    """Seed 000 quarter car: first-mode peaks and reductions against the paper's."""
    from .quarter_car import PAPER_FIRST_MODE_REDUCTION_PCT, run_scenario as run_qc

    res = run_qc(sc)
    lines = [
        "| alpha (m) | case | first-mode w (rad/s) | max x_s (mm) | mountopt reduction % | paper reduction % |",
        "|---|---|---|---|---|---|",
    ]
    for i, c in enumerate(res["cases"]):
        for r in c["by_amplitude"]:
            fm = r["first_mode"]
            paper = PAPER_FIRST_MODE_REDUCTION_PCT.get(r["amplitude_m"])
            pp = "" if i == 0 or paper is None else f"{paper[i - 1]:.2f}"
            lines.append(
                f"| {r['amplitude_m']:g} | {c['name']} | {fm['omega_rad_s']:.1f} | "
                f"{1e3 * fm['x_s_max_m']:.4f} | {r['first_mode_reduction_pct']:.1f} | {pp} |"
            )
    return "\n".join(lines)


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    ex = Path(argv[0]) if argv else Path(__file__).resolve().parents[2] / "examples"
    load = lambda n: json.loads((ex / n).read_text())  # noqa: E731
    t0 = time.perf_counter()
    print("### Seed 001, 1400 rpm, class B, 60 km/h\n")
    print(seed001_rem_vs_hem(load("ride-seed001-rem-vs-hem.json")))
    print("\n### Seed 001 Table 3 (class B, 5th gear)\n")
    print(seed001_speed_table(load("ride-seed001-speed-table.json")))
    print("\n### Seed 002, added damping, engine order 2\n")
    print(seed002_damping(load("ride-seed002-damping.json"), order=2))
    print("\n### Seed 002, added damping, engine order 1 (f = ne/60 reading)\n")
    print(seed002_damping(load("ride-seed002-damping.json"), order=1))
    print("\n### Seed 000 quarter car, first-mode peaks\n")
    print(seed000_quarter_car(load("ride-seed000-quarter-car.json")))
    print(f"\n(generated in {time.perf_counter() - t0:.1f} s)")


if __name__ == "__main__":
    main()
