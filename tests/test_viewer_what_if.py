"""The design page's What-if panel (app/web/js/design/what-if.js) in headless Chromium against
a real server holding a finished small study and a worker: tolerance rows (pattern and
factor, the study's patterns offered), a job queued with POST /api/studies/{id}/what-if whose
progress the panel shows, and a before/after table of MEAN and STDV per metric with 95 %
intervals in display names and units; one-click "halve" of the factors the Sensitivity panel
ranks on top; a pattern the study lacks named in an error line and its row marked. Skips
without Chromium as tests/test_viewer.py does."""

from __future__ import annotations

import pytest

from .browser_support import browser, page, pytestmark  # noqa: F401 (fixtures)
from .test_viewer_sensitivity import serve_with_worker


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    yield from serve_with_worker(tmp_path_factory, "viewer-what-if")


def _open(page, server, k=0):
    page.goto(f"{server.url}/design.html?study={server.study_id}&k={k}")
    page.wait_for_selector("body[data-ready]", timeout=60_000)
    assert page.get_attribute("body", "data-ready") == "1", page.inner_text("#page-error")
    assert page.is_visible("#what-if")


def _latest_document(server) -> dict:
    """The newest what-if job's document, from the store (not from the page)."""
    from app.orm import Analysis

    with server.storage.session(write=False) as s:
        job = s.query(Analysis).filter(Analysis.kind == "what-if").order_by(Analysis.created_at.desc()).first()
        assert job is not None and job.status == "done", job and (job.status, job.error)
        return job.result


def _table(page) -> list[dict]:
    return page.eval_on_selector_all(
        "#what-if-result tbody tr",
        """rows => rows.map(r => ({metric: r.dataset.metric, stat: r.dataset.stat, before: Number(r.dataset.before),
            after: Number(r.dataset.after), cells: Array.from(r.querySelectorAll('td')).map(c => c.textContent)}))""",
    )


def _run(page):
    page.click("#what-if-run")
    assert page.inner_text("#what-if-run") == "computing…"
    page.wait_for_selector("#what-if[data-state=queued], #what-if[data-state=running]", timeout=10_000)
    page.wait_for_function(
        "() => /^What-if (queued for|running on) a worker/.test(document.getElementById('what-if-status').textContent)",
        timeout=10_000,
    )
    page.wait_for_selector("#what-if[data-state=done], #what-if[data-state=error]", timeout=120_000)
    assert page.get_attribute("#what-if", "data-state") == "done", page.inner_text("#what-if-error")
    assert page.locator("#what-if-run").is_enabled() and page.inner_text("#what-if-run") == "Compute what-if"


def test_the_what_if_panel_shows_mean_and_stdv_before_and_after(server, page):
    _open(page, server)
    options = page.eval_on_selector_all("#what-if-patterns option", "os => os.map(o => o.value)")
    assert {"mounts.*.k0", "mounts.LHM.k0", "point_masses.powertrain", "**"} <= set(options), options
    page.fill("#what-if-rows .what-if-row:nth-child(1) .what-if-pattern", "mounts.LHM.k0")
    page.click("#what-if-add")
    page.fill("#what-if-rows .what-if-row:nth-child(2) .what-if-pattern", "point_masses.powertrain")
    page.fill("#what-if-rows .what-if-row:nth-child(2) .what-if-scale", "0.25")
    page.select_option("#what-if-samples", "1024")
    _run(page)

    doc = _latest_document(server)
    assert doc["scales"] == [
        {"match": "mounts.LHM.k0", "scale": 0.5},
        {"match": "point_masses.powertrain", "scale": 0.25},
    ]
    assert doc["samples"] == 1024 and doc["design"]["k"] == 0
    rows = _table(page)
    assert [(r["metric"], r["stat"]) for r in rows] == [
        (m["metric"], s) for m in doc["metrics"] for s in ("mean", "std")
    ]
    by_key = {(m["metric"], s): m[s] for m in doc["metrics"] for s in ("mean", "std")}
    for r in rows:
        stat = by_key[(r["metric"], r["stat"])]
        assert r["before"] == pytest.approx(stat["before"]["value"])
        assert r["after"] == pytest.approx(stat["after"]["value"])
        assert r["cells"][0] == ("MEAN" if r["stat"] == "mean" else "STDV")
        for cell in r["cells"][1:4]:
            assert "[" in cell and "]" in cell, cell  # the value and its interval
        assert r["cells"][4].endswith("%") or r["cells"][4] == "–"
    # a tighter powertrain scatter narrows the TRA index (it drives it: docs/sensitivity.md)
    tra = by_key[("tra_index", "std")]
    assert tra["after"]["value"] < tra["before"]["value"]

    heads = page.eval_on_selector_all("#what-if-result tbody th", "hs => hs.map(h => h.textContent)")
    assert "TRA decoupling index" in heads, heads
    assert any(h.startswith("Chassis kinetic energy") and h.endswith("[mJ]") for h in heads), heads
    ke = next(r for r in rows if r["metric"] == "chassis_ke_rms" and r["stat"] == "mean")
    shown = float(ke["cells"][1].split(" ")[0])  # mJ on the page, J in the document
    assert shown == pytest.approx(1e3 * by_key[("chassis_ke_rms", "mean")]["before"]["value"], rel=1e-3)
    caption = page.inner_text("#what-if-result caption")
    assert "mounts.LHM.k0 × 0.5" in caption and "point_masses.powertrain × 0.25" in caption, caption
    assert page.console.unexpected() == []


def test_halve_takes_the_top_ranked_factor_of_the_sensitivity(server, page):
    _open(page, server)
    assert page.is_hidden("#what-if-halve")
    page.click("#sensitivity-run")
    page.wait_for_selector("#sensitivity[data-state=done]", timeout=120_000)
    page.wait_for_selector("#what-if-halve", state="visible", timeout=10_000)
    # the chart's categories run bottom-up: the largest ST is the last one
    top = page.evaluate(
        "() => { const t = document.getElementById('sensitivity-chart').data[1]; return t.y[t.y.length - 1]; }"
    )
    buttons = page.eval_on_selector_all("#what-if-halve button", "bs => bs.map(b => b.dataset.pattern)")
    assert buttons and buttons[0] == top and len(buttons) <= 3, (buttons, top)
    page.click("#what-if-halve button:nth-of-type(1)")
    page.wait_for_selector("#what-if[data-state=done], #what-if[data-state=error]", timeout=120_000)
    assert page.get_attribute("#what-if", "data-state") == "done", page.inner_text("#what-if-error")
    doc = _latest_document(server)
    assert doc["scales"] == [{"match": "mounts.*.k0", "scale": 0.5}, {"match": top, "scale": 0.5}]
    patterns = page.eval_on_selector_all(".what-if-pattern", "is => is.map(i => i.value)")
    assert patterns == ["mounts.*.k0", top]
    assert page.console.unexpected() == []


def test_a_pattern_the_study_lacks_is_named_and_its_row_marked(server, page):
    _open(page, server)
    page.fill(".what-if-pattern", "mounts.NOPE.k0")
    page.click("#what-if-run")
    page.wait_for_selector("#what-if[data-state=error]", timeout=30_000)
    text = page.inner_text("#what-if-error")
    assert "scales.mounts.NOPE.k0" in text and "names no scattered parameter" in text, text
    assert page.get_attribute(".what-if-pattern", "aria-invalid") == "true"
    page.fill(".what-if-pattern", "")
    page.click("#what-if-run")
    assert "Row 1: give a tolerance pattern" in page.inner_text("#what-if-error")
    assert page.console.unexpected(allowed_statuses=(422,)) == []
