"""No legend or mode bar covers data: on the study page, the design page and the compare
page, at a desktop's 1440×900 and a phone's 390×844, every Plotly chart's legend and mode
bar lie outside its plot areas (each cartesian subplot's drag rectangle, a polar chart's
background), and the legend clear of the mode bar (app/web/js/charts/plot.js).

Playwright headless Chromium against a real server (tests/viewer_server.py); skips without
the browser unless MOUNTOPT_REQUIRE_BROWSER=1 (tests/browser_support.py).
"""

from __future__ import annotations

import pytest

from .browser_support import browser, pytestmark  # noqa: F401 (fixtures)
from .viewer_server import run_small_study, serve_for_module

SIZES = {"desktop": {"width": 1440, "height": 900}, "phone": {"width": 390, "height": 844}}
# The charts drawn through charts/plot.js on each page (the 3D layout is a scene, not a plot area).
STUDY_CHARTS = ("scatter", "history", "robustness")
DESIGN_CHARTS = ("loadcases", "sweep", "cloud", "contrib-bars", "contrib-polar")
COMPARE_CHARTS = ("compare-sweep", "compare-cloud", "compare-loadcases", "compare-contrib")

BOXES = """(id) => {
  const node = document.getElementById(id);
  const rect = (e) => { const b = e.getBoundingClientRect(); return [b.left, b.top, b.right, b.bottom]; };
  const areas = [...node.querySelectorAll('.nsewdrag, .polarlayer .plotbg path')].map(rect).filter((b) => b[2] > b[0] && b[3] > b[1]);
  const legend = node.querySelector('.legend'), modebar = node.querySelector('.modebar');
  return {areas, legend: legend ? rect(legend) : null, modebar: modebar ? rect(modebar) : null};
}"""


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    for srv in serve_for_module(tmp_path_factory, "viewer-layout"):
        srv.study_id = run_small_study(srv, population=16, generations=3, samples=6)
        yield srv


@pytest.fixture(params=list(SIZES))
def sized_page(request, browser):
    phone = request.param == "phone"
    context = browser.new_context(viewport=SIZES[request.param], is_mobile=phone, has_touch=phone)
    page = context.new_page()
    try:
        yield page
    finally:
        context.close()


def overlap(a, b) -> float:
    """The area (px²) two boxes [left, top, right, bottom] share."""
    w = min(a[2], b[2]) - max(a[0], b[0])
    h = min(a[3], b[3]) - max(a[1], b[1])
    return max(w, 0.0) * max(h, 0.0)


def assert_clear(page, charts) -> None:
    for chart in charts:
        boxes = page.evaluate(BOXES, chart)
        assert boxes["areas"], f"{chart}: no plot area drawn"
        for name in ("legend", "modebar"):
            box = boxes[name]
            if box is None:
                continue
            for area in boxes["areas"]:
                assert overlap(box, area) < 1.0, (chart, name, box, area)
        if boxes["legend"] and boxes["modebar"]:
            assert overlap(boxes["legend"], boxes["modebar"]) < 1.0, (chart, boxes)


def test_study_page_legends_and_mode_bars_are_clear_of_the_plots(sized_page, server):
    sized_page.goto(f"{server.url}/study.html?id={server.study_id}")
    sized_page.wait_for_selector("body[data-ready]", timeout=60_000)
    assert_clear(sized_page, STUDY_CHARTS)


def test_design_page_legends_and_mode_bars_are_clear_of_the_plots(sized_page, server):
    sized_page.goto(f"{server.url}/design.html?study={server.study_id}&k=0")
    sized_page.wait_for_selector("body[data-ready]", timeout=60_000)
    assert sized_page.get_attribute("body", "data-ready") == "1"
    assert_clear(sized_page, DESIGN_CHARTS)


def test_compare_page_legends_and_mode_bars_are_clear_of_the_plots(sized_page, server):
    pareto = server.get_json(f"/api/studies/{server.study_id}/pareto")
    ks = [d["k"] for d in pareto["designs"][:3]]
    designs = ",".join([*(f"k{k}" for k in ks), "g1i2"])
    sized_page.goto(f"{server.url}/compare.html?study={server.study_id}&designs={designs}")
    sized_page.wait_for_selector("body[data-ready]", timeout=60_000)
    assert sized_page.get_attribute("body", "data-ready") == "1", sized_page.inner_text("main")
    assert_clear(sized_page, COMPARE_CHARTS)
