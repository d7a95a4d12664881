#!/usr/bin/env python3
"""How fast the study page of a large study becomes usable, in Debian's headless Chromium.

Stores a finished study of ``--designs`` designs (10 generations × 1,000 by default; 30
variables, 6 objectives, random but plausible values, ``tests/viewer_server.store_fake_study``)
in a temporary SQLite file, starts a real ``mountopt serve`` on it (no worker), and opens
``/study.html?id=…`` ``--loads`` times after one warm-up load (which fills the HTTP cache with
plotly.min.js, as for a returning user), on a 1280×800 viewport with ``--disable-gpu``
(software WebGL, as in the browser tests).

Reports each stage of every load in ms from the start of the page's script
(``window.__viewerTimings`` of app/web/js/study-page.js): ``fetched`` (study and front in),
``paretoDrawn`` (menus and the scatter of the front), ``generationsLoaded`` (every stored
design in), **``interactive``** (all designs in the scatter, table and menus usable), then each
of the other charts and ``complete``; the median, min and max over the loads. The viewer's
target: interactive in under 2 s with 10,000 designs (docs/viewer.md, docs/benchmarks.md).

    .venv/bin/python bench/viewer_load.py
    .venv/bin/python bench/viewer_load.py --loads 10 --json docs/screenshots/perf-10k.json
"""

from __future__ import annotations

import argparse
import datetime as dt
import json
import os
import platform
import statistics
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path[:0] = [str(ROOT), str(ROOT / "bench")]

from load import start_serve  # noqa: E402 (bench/load.py: `mountopt serve` on a free port)
from tests.browser_support import ARGS, CHROMIUM, VIEWPORT  # noqa: E402 (the browser tests' Chromium set-up)

TARGET_MS = 2000


def fill_database(path: Path, n_designs: int) -> int:
    from app.main import open_storage
    from app.settings import Settings
    from tests.viewer_server import store_fake_study

    storage = open_storage(Settings(db=path, database_url=None), upgrade=True)
    try:
        return store_fake_study(storage, n_designs=n_designs, generations=10)
    finally:
        storage.engine.dispose()


def page_loads(url: str, loads: int) -> list[dict[str, int]]:
    from playwright.sync_api import sync_playwright

    results = []
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=str(CHROMIUM), headless=True, args=ARGS)
        page = browser.new_context(viewport=VIEWPORT).new_page()
        for i in range(loads + 1):
            page.goto(url)
            page.wait_for_selector("body[data-ready]", timeout=180_000)
            if page.get_attribute("body", "data-ready") != "1":
                raise SystemExit(f"viewer_load: the page did not load: {page.inner_text('#summary')}")
            if i:  # the first load only warms the cache
                results.append({k: round(v) for k, v in page.evaluate("window.__viewerTimings").items()})
        browser.close()
    return results


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--designs", type=int, default=10_000, help="stored designs (default 10,000)")
    parser.add_argument("--loads", type=int, default=5, help="timed page loads after the warm-up (default 5)")
    parser.add_argument("--json", type=Path, help="also write every load's timings to this file")
    args = parser.parse_args()
    if not CHROMIUM.exists():
        print(f"viewer_load: {CHROMIUM} is missing (apt-get install chromium)", file=sys.stderr)
        return 2
    with tempfile.TemporaryDirectory() as tmp:
        workdir = Path(tmp)
        study_id = fill_database(workdir / "viewer.sqlite", args.designs)
        proc, url = start_serve(["--db", str(workdir / "viewer.sqlite"), "--no-worker"], dict(os.environ), workdir)
        try:
            results = page_loads(f"{url}/study.html?id={study_id}", args.loads)
        finally:
            proc.terminate()
            proc.wait(timeout=30)
    print(
        f"# {dt.datetime.now(dt.timezone.utc):%Y-%m-%d %H:%M} UTC, {platform.node()}, {os.cpu_count()} cores, "
        f"{args.designs} designs, {args.loads} loads (ms from the page's script start)"
    )
    for stage in results[0]:
        values = [r[stage] for r in results if stage in r]
        print(f"{stage:>18}: median {statistics.median(values):6.0f}   min {min(values):6d}   max {max(values):6d}")
    best = min(r["interactive"] for r in results)
    median = statistics.median(r["interactive"] for r in results)
    print(
        f"interactive under {TARGET_MS} ms: {'yes' if median < TARGET_MS else 'no'} (median {median:.0f}, best {best})"
    )
    if args.json:
        args.json.write_text(json.dumps(results, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
