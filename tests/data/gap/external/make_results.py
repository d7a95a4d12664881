#!/usr/bin/env python3
"""Tabulate the black-box `mountopt gap` reports against truth.json -> results-blackbox.md.
Run from /work/main after run_blackbox.py:  .venv/bin/python tests/data/gap/external/make_results.py [OUT]"""
import json, re, sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent
OUT = Path(sys.argv[1] if len(sys.argv) > 1 else "/tmp/extgap")


def classify(exp, rep):
    v = rep["verdict"]
    if exp["verdict"] == "none":
        return "correct" if v == "none" else f"false positive ({v})"
    if exp["verdict"] == "unexplained":
        return "correct" if v == "unexplained" else f"misnamed ({v})"
    # library effect expected
    def match(e):
        return e["type"] == exp["type"] and (exp.get("mount") is None or e.get("mount") == exp["mount"])
    if v == "effect":
        first = rep["effects"][0]
        if match(first):
            return "correct" + (" (+2nd effect)" if len(rep["effects"]) > 1 else "")
        return "misnamed"
    if v == "ambiguous":
        return "ambiguous (truth listed)" if any(match(e) for e in [rep["effect"] or {}] + rep.get("ambiguous_with", []) if e) else "ambiguous"
    if v == "unexplained":
        pe = (rep.get("unexplained") or {}).get("partial_effects") or []
        return "unexplained, right partial" if pe and match(pe[0]) else "unexplained"
    return v


def named(rep):
    if rep["verdict"] == "effect":
        return " + ".join(e["label"] for e in rep["effects"]), rep["effects"][0]
    pe = (rep.get("unexplained") or {}).get("partial_effects") or []
    if pe:
        return "(partial) " + " + ".join(e["label"] for e in pe), pe[0]
    return "–", None


def true_main(exp, fitted_name):
    m = exp.get("main") or {}
    if not exp.get("comparable", False) or m.get("value") is None:
        return None
    val = m["value"]
    if isinstance(val, list):
        mm = re.match(r"k\[(\d)\]", fitted_name or "")
        return val[int(mm.group(1))] if mm else None
    return val


def table(truth, outdir, title):
    rows, counts = [], {}
    for fn, t in truth["files"].items():
        rp = outdir / fn[:-5] / "report.json"
        if not rp.exists():
            rows.append(f"| {fn} | – | not run | | | |")
            continue
        r = json.loads(rp.read_text())
        exp = t["expected"]
        cls = classify(exp, r)
        key = cls.split(" (")[0].split(",")[0]
        counts.setdefault(exp["verdict"], {}).setdefault(key, 0)
        counts[exp["verdict"]][key] += 1
        lab, first = named(r)
        if exp["verdict"] == "effect":
            e = f"effect: {exp['type']}" + (f" {exp['mount']}" if exp.get("mount") else "") + (f" {exp['axis']}" if exp.get("axis") else "")
        else:
            e = exp["verdict"]
        mp = ""
        if first is not None and first.get("main"):
            mn, mv = first["main"]["name"], first["main"]["value"]
            tv = true_main(exp, mn)
            if exp["verdict"] == "effect" and first["type"] == exp.get("type"):
                if tv is not None:
                    mp = f"{mn} {tv:.4g} → {mv:.4g} ({100 * (mv - tv) / tv:+.1f} %)"
                else:
                    mp = f"{mn} (n/c) → {mv:.4g}"
            else:
                mp = f"{mn} → {mv:.4g}"
        chi = f"{r['before']['reduced_chi2']:.4g} → {r['after']['reduced_chi2']:.4g}"
        rows.append(f"| {fn} | {t['n_channels']}×{t['n_rpm']}, {100 * t['noise_rel']:g} %"
                    f"{' per-rpm σ' if t['per_rpm_noise'] else ''}{', |F| only' if t['magnitude_only'] else ''} "
                    f"| {e} | **{r['verdict']}** — {cls} | {lab} | {mp} | {chi} |")
    head = (f"### {title}\n\n| file | channels × rpm, noise | expected | verdict — outcome | named (partial if unexplained) "
            f"| main parameter true → fitted | χ²ᵣ before → after |\n|---|---|---|---|---|---|---|\n")
    return head + "\n".join(rows) + "\n", counts


def main():
    truth = json.loads((ROOT / "truth.json").read_text())
    t1, c1 = table(truth, OUT, "Acceptance set (files in this folder)")
    parts = [t1, "Summary by expected verdict: " + json.dumps(c1) + "\n"]
    dt = ROOT / "diagnostics" / "truth.json"
    if dt.exists():
        t2, c2 = table(json.loads(dt.read_text()), OUT, "Diagnostics (diagnostics/, one richer feature switched at a time)")
        parts += [t2, "Summary: " + json.dumps(c2) + "\n"]
    (OUT / "tables.md").write_text("\n".join(parts))
    print("\n".join(parts))


if __name__ == "__main__":
    main()
