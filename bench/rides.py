#!/usr/bin/env python3
"""List reads while rides run: ``GET /api/studies`` latency with two long rides in flight.

Starts a real ``mountopt serve`` (uvicorn, a temporary SQLite store, no worker) with
``MOUNTOPT_API_THREADS=2`` (the fewest threads: a ride on the request path would hold them
both) and ``MOUNTOPT_RIDE_WORKERS=2``, submits ``--rides`` (2) full-vehicle rides of
``--duration`` (60) simulated seconds each (``examples/ride-seed001-rem-vs-hem.json``: two
cases each), and while they run reads ``GET /api/studies`` every ``--interval`` (20 ms),
one request at a time. Reports p50, p99 and max of those reads and how long the rides
took; target p99 < 100 ms (exit status 1 when missed).

    .venv/bin/python bench/rides.py
    .venv/bin/python bench/rides.py --rides 2 --duration 30 --json out.json
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import threading
import time
from pathlib import Path

import httpx

from app.service_process import service_env

sys.path.insert(0, str(Path(__file__).resolve().parent))
from load import ROOT, machine, percentile, start_serve  # noqa: E402

TARGET_P99_MS = 100.0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rides", type=int, default=2, help="rides at once (2)")
    ap.add_argument("--duration", type=float, default=60.0, help="simulated seconds of each ride (60)")
    ap.add_argument("--interval", type=float, default=0.02, help="seconds between reads (0.02)")
    ap.add_argument("--json", type=Path, help="also write the result as JSON here")
    args = ap.parse_args(argv)

    workdir = Path(tempfile.mkdtemp(prefix="mountopt-rides-"))
    env = service_env(
        PYTHONUNBUFFERED="1",
        MOUNTOPT_API_THREADS="2",
        MOUNTOPT_RIDE_WORKERS=str(args.rides),
        MOUNTOPT_MAX_PENDING_RIDES=str(max(4, args.rides)),
        MOUNTOPT_SUBMIT_RATE_LIMIT="0",
    )
    proc, url = start_serve(["--db", str(workdir / "rides.sqlite"), "--no-worker"], env, workdir)
    scenario = json.loads((ROOT / "examples" / "ride-seed001-rem-vs-hem.json").read_text(encoding="utf-8"))
    scenario["simulation"] = {**scenario.get("simulation", {}), "duration": args.duration}
    outcomes: list[tuple[int, float]] = []
    try:
        with httpx.Client(base_url=url, timeout=30) as http:
            for _ in range(20):  # warm: the first list read imports what it needs
                http.get("/api/studies")

        def ride() -> None:
            t0 = time.monotonic()
            with httpx.Client(base_url=url, timeout=3600) as h:
                r = h.post("/api/ride", json=scenario)
            outcomes.append((r.status_code, time.monotonic() - t0))

        threads = [threading.Thread(target=ride) for _ in range(args.rides)]
        for t in threads:
            t.start()
        time.sleep(1.0)
        latencies: list[float] = []
        with httpx.Client(base_url=url, timeout=30) as http:
            while any(t.is_alive() for t in threads):
                t0 = time.perf_counter()
                r = http.get("/api/studies")
                latencies.append((time.perf_counter() - t0) * 1000)
                if r.status_code != 200:
                    raise SystemExit(f"rides: GET /api/studies answered {r.status_code}")
                time.sleep(args.interval)
        for t in threads:
            t.join()
    finally:
        proc.terminate()
        proc.wait(30)
    result = {
        "command": "python bench/rides.py " + " ".join(argv if argv is not None else sys.argv[1:]),
        "machine": machine(),
        "loadavg_1min": round(os.getloadavg()[0], 2),
        "rides": [{"status": s, "seconds": round(d, 1)} for s, d in outcomes],
        "reads": len(latencies),
        "p50_ms": round(percentile(latencies, 50), 2),
        "p99_ms": round(percentile(latencies, 99), 2),
        "max_ms": round(max(latencies), 2) if latencies else None,
        "target_p99_ms": TARGET_P99_MS,
    }
    result["met"] = bool(latencies) and all(s == 200 for s, _ in outcomes) and result["p99_ms"] < TARGET_P99_MS
    took = ", ".join(f"{r['seconds']} s" for r in result["rides"])
    statuses = [r["status"] for r in result["rides"]]
    print(
        f"rides: {args.rides} rides of {args.duration:g} s ({took}, HTTP {statuses}); "
        f"{result['reads']} reads of GET /api/studies meanwhile: "
        f"p50 {result['p50_ms']} ms, p99 {result['p99_ms']} ms, max {result['max_ms']} ms "
        f"(target p99 < {TARGET_P99_MS:g} ms: {'met' if result['met'] else 'MISSED'}); "
        f"{result['machine']}, 1-min load {result['loadavg_1min']}"
    )
    if args.json:
        args.json.write_text(json.dumps(result, indent=1) + "\n")
    return 0 if result["met"] else 1


if __name__ == "__main__":
    sys.exit(main())
