#!/usr/bin/env python3
"""Run `mountopt gap` on every measurement file listed in truth.json, one after the other,
as a black box, and keep the report.json files in OUT (default /tmp/extgap).
Run from /work/main:  .venv/bin/python tests/data/gap/external/run_blackbox.py [OUT] [--diagnostics]"""
import json, subprocess, sys, time
from pathlib import Path

ROOT = Path(__file__).resolve().parent
args = [a for a in sys.argv[1:] if not a.startswith("--")]
HERE = ROOT / "diagnostics" if "--diagnostics" in sys.argv else ROOT
OUT = Path(args[0] if args else "/tmp/extgap")
truth = json.loads((HERE / "truth.json").read_text())
for fn in truth["files"]:
    out = OUT / fn[:-5]
    t0 = time.time()
    p = subprocess.run([str(ROOT.parents[3] / ".venv/bin/mountopt"), "gap", str(HERE / fn), "--out", str(out)],
                       capture_output=True, text=True)
    line = [l for l in p.stdout.splitlines() if l.startswith("verdict")]
    print(f"{fn:34s} rc={p.returncode} {time.time()-t0:5.1f}s {line[0] if line else p.stderr.strip()[:200]}", flush=True)
