#!/usr/bin/env python3
"""Bounded read-load test of the service on loopback.

Starts a real ``mountopt serve`` (uvicorn) on a free port with a temporary SQLite
database, runs a few small studies to completion (so there are final fronts to read),
then submits a large study that keeps the worker busy, and while it runs sends read
requests on a fixed open-loop schedule (``--rate`` per second for ``--duration`` seconds,
default 200/s for 60 s: 12,000 requests) spread round-robin over

- ``GET /api/studies?limit=20`` (list),
- ``GET /api/studies/{id}`` (one study, with its hypervolume history),
- ``GET /api/studies/{id}/pareto`` (the front; the running study's is the live front of
  its latest generation),

with ids cycling over the finished studies and the running one. Latency is measured from
each request's *scheduled* send time to the end of its response, so a client or server
that falls behind is charged for the wait (no coordinated omission). An error is a
transport failure, a timeout (``--timeout``, 5 s) or any status other than 200.

Reports p50, p90, p99 and max latency, the errors, and the achieved rate, overall and per
endpoint; targets: zero errors and p99 < 100 ms (exit status 1 when missed).

``--burst N --connections C`` runs the closed-loop case instead: C keep-alive connections
(100 by default) each send ``GET /api/studies?limit=20`` back to back until N requests
(2000) are answered, as many clients arriving at once would. Latency is then queueing:
with C requests always in flight and a throughput of X requests/s, each waits C / X on
average (Little's law), whatever the server does per request; the report gives both, and
the time the app itself spent (``Server-Timing``).

    .venv/bin/python bench/load.py      # plain `mountopt serve` (its worker is a child process, nice 10, 1 kernel thread)
    .venv/bin/python bench/load.py --rate 50 --duration 10 --json out.json
    .venv/bin/python bench/load.py --burst 2000 --connections 100
"""

from __future__ import annotations

import argparse
import asyncio
import datetime as dt
import json
import os
import platform
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from urllib.parse import urlsplit

import httpx

from app import service_process
from app.service_process import small_study

ROOT = Path(__file__).resolve().parent.parent
TARGET_P99_MS = 100.0


def start_serve(args: list[str], env: dict[str, str], workdir: Path) -> tuple[subprocess.Popen, str]:
    """``mountopt serve --no-example ARGS`` (app/service_process.py) in ``workdir``, its log
    ``workdir/serve.log``: the process and its URL; exits with the log's tail if it does not start."""
    try:
        return service_process.start_serve(["--no-example", *args], env=env, cwd=workdir, log=workdir / "serve.log")
    except service_process.ServeFailed as exc:
        raise SystemExit(f"load: {exc}") from None


def wait_status(http: httpx.Client, sid: int, statuses: set[str], timeout: float) -> dict:
    deadline = time.time() + timeout
    while True:
        d = http.get(f"/api/studies/{sid}").json()
        if d["status"] in statuses:
            return d
        if time.time() > deadline:
            raise SystemExit(f"load: study {sid} is {d['status']}, not {statuses}, after {timeout:g} s")
        time.sleep(0.2)


def percentile(values: list[float], q: float) -> float:
    if not values:
        return float("nan")
    s = sorted(values)
    k = max(0, min(len(s) - 1, int(round(q / 100 * len(s) + 0.5)) - 1))
    return s[k]


class Connections:
    """A fixed pool of keep-alive HTTP/1.1 connections speaking just enough HTTP for these
    GETs (status line, headers, a Content-Length body).

    The load client shares two cores with the server and the study: httpx spent 35-97 % of
    a core on 200 requests/s and grew with the run, and its own queueing became the
    latency measured (docs/benchmarks.md). This costs a small fraction of that.
    """

    def __init__(self, url: str, size: int):
        u = urlsplit(url)
        self.host, self.port = u.hostname, u.port or 80
        self.size = size
        self.idle: asyncio.Queue = asyncio.Queue()

    async def open(self) -> None:
        for _ in range(self.size):
            self.idle.put_nowait(await asyncio.open_connection(self.host, self.port))

    async def get(self, path: str, timeout: float) -> tuple[int, dict[str, str], bytes]:
        """(status, headers, body); the connection goes back to the pool, or is replaced
        after any failure (the failure is raised)."""
        reader, writer = await self.idle.get()
        try:
            writer.write(f"GET {path} HTTP/1.1\r\nHost: {self.host}:{self.port}\r\n\r\n".encode())
            head = await asyncio.wait_for(reader.readuntil(b"\r\n\r\n"), timeout)
            lines = head.decode("latin-1").split("\r\n")
            status = int(lines[0].split(" ", 2)[1])
            headers = {}
            for line in lines[1:]:
                if ":" in line:
                    k, v = line.split(":", 1)
                    headers[k.strip().lower()] = v.strip()
            body = await asyncio.wait_for(reader.readexactly(int(headers.get("content-length", "0"))), timeout)
        except BaseException:
            writer.close()
            self.idle.put_nowait(await asyncio.open_connection(self.host, self.port))
            raise
        self.idle.put_nowait((reader, writer))
        return status, headers, body

    async def close(self) -> None:
        while not self.idle.empty():
            _, writer = self.idle.get_nowait()
            writer.close()


async def run_load(
    url: str,
    paths: list[tuple[str, str]],
    rate: float,
    duration: float,
    timeout: float,
    warmup: float,
    concurrency: int = 32,
) -> tuple[list[dict], float]:
    n = int(rate * duration)
    results: list[dict] = []
    # At most `concurrency` requests in flight, one per connection of the pool. A request
    # that waits for a free connection is still timed from its scheduled send time, so the
    # wait is charged to the latency.
    pool = Connections(url, concurrency)
    await pool.open()
    loop = asyncio.get_running_loop()

    async def one(kind: str, path: str, at: float, record: bool) -> None:
        status, error, app_ms = None, None, None
        sent = loop.time()
        try:
            status, headers, _ = await pool.get(path, timeout)
            if status != 200:
                error = f"HTTP {status}"
            app_ms = _app_ms(headers.get("server-timing", ""))
        except Exception as exc:  # noqa: BLE001
            error = type(exc).__name__
        end = loop.time()
        if record:
            results.append(
                {
                    "kind": kind,
                    "status": status,
                    "error": error,
                    "latency": end - at,
                    "service": end - sent,
                    "lag": sent - at,
                    "app_ms": app_ms,
                    "at": at - t0,
                }
            )

    async def schedule(count: int, record: bool) -> float:
        nonlocal t0
        tasks = []
        t0 = loop.time() + 0.2
        for i in range(count):
            at = t0 + i / rate
            if (delay := at - loop.time()) > 0:
                await asyncio.sleep(delay)
            kind, path = paths[i % len(paths)]
            tasks.append(asyncio.create_task(one(kind, path, at, record)))
        await asyncio.gather(*tasks)
        return loop.time() - t0

    t0 = 0.0
    try:
        await schedule(int(warmup * rate), False)  # warm-up (not recorded): connections, caches
        elapsed = await schedule(n, True)
    finally:
        await pool.close()
    return results, elapsed


async def run_burst(url: str, path: str, total: int, connections: int, timeout: float) -> tuple[list[dict], float]:
    """``connections`` clients, each sending ``path`` back to back on its own keep-alive
    connection, until ``total`` requests are answered (closed loop)."""
    pool = Connections(url, connections)
    await pool.open()
    loop = asyncio.get_running_loop()
    results: list[dict] = []
    left = [total]
    t0 = loop.time()

    async def client() -> None:
        while left[0] > 0:
            left[0] -= 1
            status, error, app_ms = None, None, None
            sent = loop.time()
            try:
                status, headers, _ = await pool.get(path, timeout)
                if status != 200:
                    error = f"HTTP {status}"
                app_ms = _app_ms(headers.get("server-timing", ""))
            except Exception as exc:  # noqa: BLE001
                error = type(exc).__name__
            end = loop.time()
            results.append(
                {
                    "kind": "list",
                    "status": status,
                    "error": error,
                    "latency": end - sent,
                    "service": end - sent,
                    "lag": 0.0,
                    "app_ms": app_ms,
                    "at": sent - t0,
                }
            )

    try:
        await asyncio.gather(*(client() for _ in range(connections)))
    finally:
        await pool.close()
    return results, loop.time() - t0


def _app_ms(header: str) -> float | None:
    """The app's own time from ``Server-Timing: app;dur=<ms>`` (app/api/timing.py)."""
    m = re.search(r"app;dur=([0-9.]+)", header)
    return float(m.group(1)) if m else None


def summarise(rows: list[dict]) -> dict:
    lat = [r["latency"] * 1000 for r in rows]
    app = [r["app_ms"] for r in rows if r.get("app_ms") is not None]
    return {
        "requests": len(rows),
        "errors": sum(1 for r in rows if r["error"]),
        "p50_ms": round(percentile(lat, 50), 2),
        "p90_ms": round(percentile(lat, 90), 2),
        "p99_ms": round(percentile(lat, 99), 2),
        "max_ms": round(max(lat), 2) if lat else None,
        "mean_ms": round(statistics.fmean(lat), 2) if lat else None,
        "max_client_lag_ms": round(max(r["lag"] for r in rows) * 1000, 2) if rows else None,
        # the app's own share (Server-Timing): the rest is queueing before the app and the client
        "app_p50_ms": round(percentile(app, 50), 2),
        "app_p99_ms": round(percentile(app, 99), 2),
        "app_max_ms": round(max(app), 2) if app else None,
    }


def _buckets(rows: list[dict]) -> dict[int, list[dict]]:
    out: dict[int, list[dict]] = {}
    for r in rows:
        out.setdefault(int(r["at"]), []).append(r)
    return dict(sorted(out.items()))


def machine() -> str:
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{cpu}, {os.cpu_count()} logical CPUs, {platform.system()} {platform.release()}, Python {platform.python_version()}"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rate", type=float, default=200.0, help="requests per second (200)")
    ap.add_argument("--duration", type=float, default=60.0, help="seconds of recorded load (60)")
    ap.add_argument("--warmup", type=float, default=3.0, help="seconds of unrecorded warm-up load (3)")
    ap.add_argument("--timeout", type=float, default=5.0, help="per-request timeout in seconds (5)")
    ap.add_argument("--concurrency", type=int, default=32, help="requests in flight at most (32)")
    ap.add_argument("--json", type=Path, help="also write the result as JSON here")
    ap.add_argument("--burst", type=int, help="closed loop instead: this many list reads over --connections")
    ap.add_argument("--connections", type=int, default=100, help="connections of --burst (100)")
    ap.add_argument("--serve-arg", action="append", default=[], help="one more argument of `mountopt serve`")
    args = ap.parse_args(argv)

    workdir = Path(tempfile.mkdtemp(prefix="mountopt-load-"))
    db = workdir / "load.sqlite"
    env = service_process.service_env(PYTHONUNBUFFERED="1", MOUNTOPT_WORKER_POLL_S="0.2")
    serve_args = ["--db", str(db), "--workers", "1", *args.serve_arg]
    proc, url = start_serve(serve_args, env, workdir)
    procs = [proc]
    try:
        with httpx.Client(base_url=url, timeout=30) as http:
            done = []
            for seed in (1, 2, 3):
                r = http.post(
                    "/api/studies",
                    json=small_study(f"load: finished {seed}", population=24, generations=4, samples=4, seed=seed),
                )
                r.raise_for_status()
                done.append(r.json()["id"])
            for sid in done:
                d = wait_status(http, sid, {"succeeded", "failed"}, 180)
                if d["status"] != "succeeded":
                    raise SystemExit(f"load: seed study {sid} failed: {d['error']}")
            # the study that runs during the test: long enough to outlast it
            big = http.post(
                "/api/studies", json=small_study("load: running", population=64, generations=1500, samples=16, seed=7)
            )
            big.raise_for_status()
            running = big.json()["id"]
            before = wait_status(http, running, {"running"}, 60)
            while http.get(f"/api/studies/{running}").json()["generations_done"] < 1:
                time.sleep(0.1)
            before = http.get(f"/api/studies/{running}").json()

        ids = [*done, running]
        paths = []
        for i in range(len(ids) * 3):
            sid = ids[i % len(ids)]
            paths += [
                ("list", "/api/studies?limit=20"),
                ("study", f"/api/studies/{sid}"),
                ("pareto", f"/api/studies/{sid}/pareto"),
            ]
        started = dt.datetime.now(dt.timezone.utc)
        load_before = os.getloadavg()
        if args.burst:
            asyncio.run(run_burst(url, "/api/studies?limit=20", min(args.burst, 200), args.connections, args.timeout))
            rows, elapsed = asyncio.run(
                run_burst(url, "/api/studies?limit=20", args.burst, args.connections, args.timeout)
            )
        else:
            rows, elapsed = asyncio.run(
                run_load(url, paths, args.rate, args.duration, args.timeout, args.warmup, args.concurrency)
            )

        load_after = os.getloadavg()
        with httpx.Client(base_url=url, timeout=30) as http:
            after = http.get(f"/api/studies/{running}").json()
        if after["status"] != "running":
            print(f"load: warning: the background study ended ({after['status']}) during the test", file=sys.stderr)
    finally:
        for p in procs:
            p.terminate()
        for p in procs:
            try:
                p.wait(30)
            except subprocess.TimeoutExpired:
                p.kill()

    overall = summarise(rows)
    result = {
        "command": "python bench/load.py " + " ".join(argv if argv is not None else sys.argv[1:]),
        "date": started.isoformat(timespec="seconds"),
        "machine": machine(),
        "worker": "embedded child process (nice 10, 1 kernel thread)",
        "loadavg_1min_before_after": [round(load_before[0], 2), round(load_after[0], 2)],
        "rate_per_s": args.rate,
        "duration_s": args.duration,
        "achieved_rate_per_s": round(len(rows) / elapsed, 1) if elapsed else None,
        "overall": overall,
        "by_endpoint": {k: summarise([r for r in rows if r["kind"] == k]) for k in ("list", "study", "pareto")},
        "error_kinds": sorted({r["error"] for r in rows if r["error"]}),
        "background_study": {
            "id": running,
            "generations_before": before["generations_done"],
            "generations_after": after["generations_done"],
            "status_after": after["status"],
        },
        "targets": {"errors": 0, "p99_ms": TARGET_P99_MS},
        "per_second": [
            {
                "s": sec,
                **{
                    k: v
                    for k, v in summarise(b).items()
                    if k in ("requests", "errors", "p50_ms", "p99_ms", "max_client_lag_ms", "app_p99_ms")
                },
            }
            for sec, b in _buckets(rows).items()
        ],
        "slowest": [
            {k: (round(v * 1000, 2) if k in ("latency", "service", "lag") else v) for k, v in r.items()}
            for r in sorted(rows, key=lambda r: -r["latency"])[:20]
        ],
    }
    if args.burst:
        rate = len(rows) / elapsed if elapsed else 0.0
        result.update(
            mode=f"burst: {args.burst} list reads over {args.connections} connections (closed loop)",
            connections=args.connections,
            littles_law_mean_ms=round(1000 * args.connections / rate, 1) if rate else None,
        )
        o = overall
        print(
            f"load: burst of {o['requests']} list reads over {args.connections} "
            f"connections: {rate:.0f} requests/s; latency p50 {o['p50_ms']} ms, p99 {o['p99_ms']} ms, max "
            f"{o['max_ms']} ms, errors {o['errors']}; in the app p50 {o['app_p50_ms']} ms, p99 "
            f"{o['app_p99_ms']} ms; queueing alone gives a mean of {result['littles_law_mean_ms']} ms "
            f"({args.connections} in flight / {rate:.0f} per s)"
        )
    result["met"] = overall["errors"] == 0 and overall["p99_ms"] < TARGET_P99_MS
    if args.burst:
        if args.json:
            args.json.write_text(json.dumps(result, indent=1) + "\n")
        return 0 if result["met"] else 1
    o = overall
    print(
        f"load: {o['requests']} requests at {result['achieved_rate_per_s']}/s (target {args.rate:g}/s) for "
        f"{args.duration:g} s, worker {result['worker']}: p50 {o['p50_ms']} ms, p90 {o['p90_ms']} ms, "
        f"p99 {o['p99_ms']} ms, max {o['max_ms']} ms, errors {o['errors']}; of it in the app "
        f"(Server-Timing): p50 {o['app_p50_ms']} ms, p99 {o['app_p99_ms']} ms, max {o['app_max_ms']} ms"
    )
    for kind, s in result["by_endpoint"].items():
        print(
            f"  {kind:6s}: {s['requests']} requests, p50 {s['p50_ms']} ms, p99 {s['p99_ms']} ms, "
            f"max {s['max_ms']} ms, errors {s['errors']}; in the app p99 {s['app_p99_ms']} ms"
        )
    bs = result["background_study"]
    print(
        f"  background study {bs['id']}: generations {bs['generations_before']} -> {bs['generations_after']} "
        f"during the test ({bs['status_after']})"
    )
    print(
        f"  machine: {result['machine']}; 1-min load average {result['loadavg_1min_before_after'][0]} before, "
        f"{result['loadavg_1min_before_after'][1]} after"
    )
    print(f"  targets (0 errors, p99 < {TARGET_P99_MS:g} ms): {'met' if result['met'] else 'MISSED'}")
    if args.json:
        args.json.write_text(json.dumps(result, indent=1) + "\n")
    return 0 if result["met"] else 1


if __name__ == "__main__":
    sys.exit(main())
