"""The clean-room evaluation of the model-gap workflow, on cases it was not built from.

The cases come from ``tests/data/gap/cleanroom/generate.py``: an independent simulator of two
vehicles, written from the physics alone, with its own parameterisation of every effect, that
draws its truths from a broad prior (its README.md). Its manifest splits the cases once into a
development half and a test half. The workflow is tuned on the first; the second is run and
reported once (docs/gap-validation.md).

    python -m solver.gap.cleanroom --split dev [--limit N] [--workers 2] [--out rows.json]
    python -m solver.gap.cleanroom --split test --out rows.json --markdown report.md

Scoring (per case; ``expected`` lists the truth's effects in the workflow's vocabulary):

- a library truth is *named right* when the verdict is ``effect``, ``partial`` or ``weak``
  and the first named effect has the type and target of one of the expected effects
  (target: the mount, the same group of mounts for a compound, or none); the ``weak`` ones
  are counted apart;
- a null is a *false positive* unless the verdict is ``none``;
- an out-of-library truth must not get a plain ``effect`` verdict;
- the main quantity is *recovered* when ``|fitted − true| ≤ max(0.1·|true|, 3σ)``, σ the
  fit's 1-σ.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from .verdict import Verdict

ROOT = Path(__file__).resolve().parents[2]
GENERATOR = ROOT / "tests" / "data" / "gap" / "cleanroom" / "generate.py"
# A truth whose signal (Σ|y_true − y_nominal|²/σ², after the best common phase when the phase
# reference is unknown) is below this cannot be named reliably by any method: fitting the
# true effect gains that χ² less p·ln n ≈ 8p, and it must also clear the ΔBIC threshold and
# the ambiguity margin. Fixed before the held-out run; both shares are reported.
DETECTABLE_CHI2 = 100.0
OUTCOMES = (
    "right",
    "partial right",
    "wrong type",
    "wrong target",
    "ambiguous",
    "none",
    "unexplained",
    "partial wrong",
    "weak right",
    "weak wrong",
    "effect",
    "partial",
    "weak",
    "error",
)
#: What a verdict that names effects makes of a library truth whose first effect is right.
RIGHT_OUTCOME = {"effect": "right", "partial": "partial right", "weak": "weak right"}


#: The manifest fields of a case that every row of the report carries.
CASE_FIELDS = (
    "id",
    "vehicle",
    "split",
    "class",
    "family",
    "noise_rel",
    "phase_reference",
    "coordinate_points",
    "signal_chi2",
    "signal_chi2_phase_free",
    "expected",
    "main",
    "truth",
)


def generate(out_dir: Path, seed: int | None = None) -> list[dict]:
    """Write the clean-room cases into ``out_dir``; returns the manifest."""
    cmd = [sys.executable, str(GENERATOR), "--out", str(out_dir)] + ([] if seed is None else ["--seed", str(seed)])
    subprocess.run(cmd, check=True, cwd=GENERATOR.parent, stdout=subprocess.DEVNULL)
    return json.loads((out_dir / "manifest.json").read_text())


def matches(named: dict, expected: dict) -> tuple[bool, bool]:
    """(type right, type and target right) of a named effect against one expected effect."""
    if named["type"] != expected["type"]:
        return False, False
    target = expected.get("target")
    if target is None:
        return True, named.get("target") is None
    if target == "compound":
        return True, bool(named.get("mounts")) and set(named["mounts"]) == set(expected.get("mounts") or [])
    return True, named.get("mount") == target and not named.get("mounts")


def fitted_main(named: dict, main_name: str) -> tuple[float, float] | None:
    """The named effect's value and 1-σ of the truth's main quantity, where it has one."""
    m, params = named["main"], named["parameters"]
    if m["name"] == main_name:
        return m["value"], m["std"]
    alias = {
        "mass_ratio": "mass_scale",
        "scale": "scale",
        "gas_torque_scale": "gas_torque_scale",
        "loss_angle_delta_deg": "loss_angle_delta_deg",
        "frequency_hz": "frequency_hz",
    }.get(main_name)
    if alias and alias in params:
        return params[alias]["value"], params[alias]["std"]
    if main_name == "k_max" and m["name"].startswith("k["):
        return m["value"], m["std"]
    return None


def run_case(entry: dict, data_dir: str) -> dict:
    from .measurement import load_measurement_file
    from .workflow import run_gap

    t0 = time.perf_counter()
    try:
        rep = run_gap(load_measurement_file(Path(data_dir) / entry["file"]))
    except Exception as exc:  # a case that fails is counted as such, not dropped
        return _failed(entry, f"{type(exc).__name__}: {exc}", time.perf_counter() - t0)
    elapsed = time.perf_counter() - t0
    named = [
        {k: e[k] for k in ("type", "label", "mount", "mounts", "target", "axis", "main", "parameters")}
        for e in rep["effects"]
    ]
    row = {k: entry.get(k) for k in CASE_FIELDS}
    row.update(
        verdict=rep["verdict"],
        named=named,
        elapsed_s=elapsed,
        first_effect_removed=rep.get("first_effect_removed"),
        ambiguous_with=[a["label"] for a in rep["ambiguous_with"]],
        before_reduced_chi2=rep["before"]["reduced_chi2"],
        after_reduced_chi2=rep["after"]["reduced_chi2"],
        after_band=rep["after"]["consistent_band"],
        consistent=rep["after"]["consistent"],
        outside_library_dbic=(rep["outside_library_fit"] or {}).get("dbic"),
    )
    return classify(row)


def _failed(entry: dict, error: str, elapsed: float) -> dict:
    row = {k: entry.get(k) for k in CASE_FIELDS}
    row.update(
        verdict="error",
        error=error,
        named=[],
        elapsed_s=elapsed,
        first_effect_removed=None,
        ambiguous_with=[],
        before_reduced_chi2=float("nan"),
        after_reduced_chi2=float("nan"),
        after_band=[0.0, 0.0],
        consistent=False,
    )
    return classify(row)


def classify(row: dict) -> dict:
    """Add the outcome (one of OUTCOMES for library truths) and the main-quantity check."""
    exp, named, v = row["expected"], row["named"], row["verdict"]
    first = named[0] if named else None
    outcome = v
    if row["class"] == "library" and first and v in RIGHT_OUTCOME:
        hits = [matches(first, e) for e in exp]
        if any(both for _, both in hits):
            outcome = RIGHT_OUTCOME[v]
        elif v != "effect":
            outcome = f"{v} wrong"
        else:
            outcome = "wrong target" if any(t for t, _ in hits) else "wrong type"
    row["outcome"] = outcome
    row["named_right"] = outcome in RIGHT_OUTCOME.values()
    row["main_fitted"] = row["main_std"] = row["main_ok"] = None
    if first is not None and row["named_right"] and row.get("main") and matches(first, exp[0])[1]:
        got = fitted_main(first, row["main"]["name"])
        if got is not None:
            value, std = got
            true = _comparable_truth(row)
            row["main_fitted"], row["main_std"] = value, std
            row["main_ok"] = bool(abs(value - true) <= max(0.1 * abs(true), 3 * std))
    return row


def _comparable_truth(row: dict) -> float:
    """The truth's main value, on the workflow's definition where the two differ: a
    hydromount's fluid-column resonance ``sqrt((k1 + k2)/m)/2π`` (the manifest gives the peak
    of the loss angle, which the damping of the column moves)."""
    if row["main"]["name"] == "resonance_hz":
        for e in (row.get("truth") or {}).get("effects", []):
            if "column_hz" in e:
                return float(e["column_hz"])
    return float(row["main"]["value"])


def _signal(row: dict) -> float:
    key = "signal_chi2_phase_free" if row.get("phase_reference") == "unknown" else "signal_chi2"
    return float(row.get(key) or 0.0)


def figures(rows: list[dict]) -> dict:
    lib = [r for r in rows if r["class"] == "library"]
    null = [r for r in rows if r["class"] == "null"]
    ool = [r for r in rows if r["class"] == "out_of_library"]
    mains = [r for r in lib if r["main_ok"] is not None]
    effect = [r for r in rows if r["verdict"] == Verdict.EFFECT]
    strong = [r for r in lib if _signal(r) >= DETECTABLE_CHI2]
    return {
        "detectable": len(strong),
        "detectable_named_right": sum(r["named_right"] for r in strong),
        "detectable_named_right_share": sum(r["named_right"] for r in strong) / max(len(strong), 1),
        "cases": len(rows),
        "library": len(lib),
        "named_right": sum(r["named_right"] for r in lib),
        "named_right_share": sum(r["named_right"] for r in lib) / max(len(lib), 1),
        "nulls": len(null),
        "null_false_positives": sum(r["verdict"] != Verdict.NONE for r in null),
        "null_fp_share": sum(r["verdict"] != Verdict.NONE for r in null) / max(len(null), 1),
        "out_of_library": len(ool),
        "ool_plain_effect": sum(r["verdict"] == Verdict.EFFECT for r in ool),
        "ool_weak": sum(r["verdict"] == Verdict.WEAK for r in ool),
        "weak_right": sum(r["outcome"] == "weak right" for r in lib),
        "ool_detectable": sum(_signal(r) >= DETECTABLE_CHI2 for r in ool),
        "ool_detectable_plain_effect": sum(
            r["verdict"] == Verdict.EFFECT and _signal(r) >= DETECTABLE_CHI2 for r in ool
        ),
        "main_checked": len(mains),
        "main_ok": sum(r["main_ok"] for r in mains),
        "main_ok_share": sum(r["main_ok"] for r in mains) / max(len(mains), 1),
        "effect_verdicts": len(effect),
        "effect_chi2_in_band": sum(r["after_band"][0] <= r["after_reduced_chi2"] <= r["after_band"][1] for r in effect),
        "max_elapsed_s": max((r["elapsed_s"] for r in rows), default=0.0),
        "median_elapsed_s": float(np.median([r["elapsed_s"] for r in rows])) if rows else 0.0,
    }


def markdown(rows: list[dict], fig: dict) -> str:
    """The report: confusion matrix by family (for nulls and out-of-library truths the
    columns are the verdicts: ``effect``, ``partial``, ``weak``, ``ambiguous``, ``none``,
    ``unexplained``), main-quantity recovery, χ²ᵣ band, time."""
    lib_cols = list(OUTCOMES)
    fams = sorted({(r["class"], r["family"]) for r in rows})
    out = ["| class / family | cases | " + " | ".join(lib_cols) + " |", "|---|---:|" + "---:|" * len(lib_cols)]
    for cls, fam in fams:
        mine = [r for r in rows if (r["class"], r["family"]) == (cls, fam)]
        counts = [sum(r["outcome"] == c for r in mine) for c in lib_cols]
        cells = " | ".join(str(c) if c else "·" for c in counts)
        out.append(f"| {cls} / {fam} | {len(mine)} | {cells} |")
    out += [
        "",
        f"- library truths named right (type and target; partial and weak count): **{fig['named_right']}/{fig['library']}** "
        f"({100 * fig['named_right_share']:.1f} %); of them `weak` (a gap below 5 standard deviations of the noise): "
        f"{fig['weak_right']}",
        f"- of them with a signal χ² ≥ {DETECTABLE_CHI2:.0f} (detectable): **{fig['detectable_named_right']}/{fig['detectable']}** "
        f"({100 * fig['detectable_named_right_share']:.1f} %)",
        f"- false positives on nulls: **{fig['null_false_positives']}/{fig['nulls']}** ({100 * fig['null_fp_share']:.1f} %)",
        f"- out-of-library truths with a plain `effect` verdict: **{fig['ool_plain_effect']}/{fig['out_of_library']}**; "
        f"of the detectable ones: **{fig['ool_detectable_plain_effect']}/{fig['ool_detectable']}**; "
        f"with a `weak` verdict: {fig['ool_weak']}",
        f"- main quantity within max(10 %, 3σ): **{fig['main_ok']}/{fig['main_checked']}** ({100 * fig['main_ok_share']:.1f} %)",
        f"- χ²ᵣ after the fix inside the noise band, `effect` verdicts: **{fig['effect_chi2_in_band']}/{fig['effect_verdicts']}**",
        f"- time per case (`run_gap`): median {fig['median_elapsed_s']:.1f} s, max {fig['max_elapsed_s']:.1f} s",
        "",
    ]
    lib = [r for r in rows if r["class"] == "library"]
    for label, keep in (
        ("unknown phase reference", lambda r: r["phase_reference"] == "unknown"),
        ("sensor points by coordinates", lambda r: r["coordinate_points"]),
        ("two effects", lambda r: len(r["expected"]) > 1),
    ):
        mine = [r for r in lib if keep(r)]
        out.append(f"- {label}: {sum(r['named_right'] for r in mine)}/{len(mine)} named right")
    effect = [r["after_reduced_chi2"] for r in rows if r["verdict"] == Verdict.EFFECT]
    if effect:
        out.append(f"- χ²ᵣ after the fix, `effect` verdicts: {min(effect):.3f}–{max(effect):.3f}")
    out.append("")
    out += ["| main quantity | cases | within max(10 %, 3σ) | median abs. relative error |", "|---|---:|---:|---:|"]
    for name in sorted({r["main"]["name"] for r in rows if r["main_ok"] is not None}):
        mine = [r for r in rows if r["main_ok"] is not None and r["main"]["name"] == name]
        err = [abs(r["main_fitted"] - _comparable_truth(r)) / abs(_comparable_truth(r)) for r in mine]
        out.append(
            f"| {name} | {len(mine)} | {sum(r['main_ok'] for r in mine)} | {100 * float(np.median(err)):.1f} % |"
        )
    misses = [
        r
        for r in rows
        if (r["class"] == "library" and not r["named_right"])
        or (r["class"] != "library" and r["verdict"] not in (Verdict.NONE, Verdict.UNEXPLAINED))
    ]
    if misses:
        out += [
            "",
            "Cases not named right (library), and nulls or out-of-library truths given a name:",
            "",
            "| case | family | signal χ² | verdict | first named | expected |",
            "|---|---|---:|---|---|---|",
        ]
        for r in misses:
            first = r["named"][0]["label"] if r["named"] else "–"
            exp = ", ".join(f"{e['type']} {e.get('target') or ''}".strip() for e in r["expected"]) or "–"
            out.append(f"| {r['id']} | {r['family']} | {_signal(r):.3g} | {r['verdict']} | {first} | {exp} |")
    return "\n".join(out) + "\n"


def _json(obj: object) -> str:
    return json.dumps(obj, default=lambda o: o.item() if hasattr(o, "item") else str(o))


def run_all(entries: list[dict], data_dir: Path, workers: int, log: Path | None = None) -> list[dict]:
    """Run the cases; each row is also appended to ``log`` (JSON lines) as it completes."""
    rows = []
    with ProcessPoolExecutor(max(workers, 1), mp_context=multiprocessing.get_context("spawn")) as ex:
        for row in ex.map(run_case, entries, [str(data_dir)] * len(entries)):
            rows.append(row)
            if log is not None:
                with log.open("a") as f:
                    f.write(_json(row) + "\n")
    return rows


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m solver.gap.cleanroom", description=__doc__.split("\n\n")[0])
    ap.add_argument("--split", choices=("dev", "test", "all"), default="dev")
    ap.add_argument("--data", type=Path, help="a folder generate.py wrote (default: generate into a temporary one)")
    ap.add_argument(
        "--seed", type=int, help="generate with this seed of the prior (default: the generator's own; not with --data)"
    )
    ap.add_argument("--limit", type=int, help="the first N cases of the split only")
    ap.add_argument("--ids", nargs="*", help="only these case ids")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", type=Path, help="write the rows (JSON)")
    ap.add_argument("--markdown", type=Path, help="write the report (Markdown)")
    ap.add_argument("--from-json", type=Path, help="do not run: report the rows of an earlier --out file")
    ap.add_argument(
        "--write-docs", action="store_true", help="replace the clean-room section of docs/gap-validation.md"
    )
    args = ap.parse_args(argv)
    if args.from_json:
        rows = json.loads(args.from_json.read_text())["rows"]
    else:
        rows = _run(args)
    fig = figures(rows)
    if args.out and not args.from_json:
        args.out.write_text(_json({"figures": fig, "rows": rows}))
    text = markdown(rows, fig)
    if args.markdown:
        args.markdown.write_text(text)
    if args.write_docs:
        doc = ROOT / "docs" / "gap-validation.md"
        body = doc.read_text()
        a, b = "<!-- cleanroom:begin -->", "<!-- cleanroom:end -->"
        i, j = body.index(a) + len(a), body.index(b)
        doc.write_text(body[:i] + "\n" + text + body[j:])
    print(text)
    return 0


def _run(args: argparse.Namespace) -> list[dict]:
    with tempfile.TemporaryDirectory() as tmp:
        data = args.data or Path(tmp)
        manifest = json.loads((data / "manifest.json").read_text()) if args.data else generate(data, args.seed)
        entries = [e for e in manifest if args.split == "all" or e["split"] == args.split]
        if args.ids:
            entries = [e for e in entries if e["id"] in set(args.ids)]
        entries = entries[: args.limit] if args.limit else entries
        return run_all(entries, data, args.workers, args.out.with_suffix(".jsonl") if args.out else None)


if __name__ == "__main__":
    sys.exit(main())
