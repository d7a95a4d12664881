"""Labels fit on a phone (390×844): the MEAN/STDV charts' x titles lie inside the chart
(app/web/js/charts/robustness.js), the scatter matrix's texts do not overprint
(app/web/js/charts/splom.js), and the load-case chart's axis labels neither overlap nor
leave the chart, its lmax marks no wider than their bar groups (app/web/js/design/load-cases.js).

Playwright headless Chromium against a real server (tests/viewer_server.py); skips without
the browser unless MOUNTOPT_REQUIRE_BROWSER=1 (tests/browser_support.py).
"""

from __future__ import annotations

import pytest

from .browser_support import browser, pytestmark, sized_context, sized_page  # noqa: F401 (fixtures)
from .browser_support import study_server as server  # noqa: F401 (fixture)
from .viewer_boxes import RECT

# Sub-pixel rounding of the text boxes (px).
SLACK = 1.0


@pytest.fixture
def phone_page(browser):
    context = sized_context(browser, "phone")
    try:
        yield context.new_page()
    finally:
        context.close()


def overlap(a, b) -> tuple[float, float]:
    """How far (px) two boxes [left, top, right, bottom] overlap in x and in y (≤ 0: apart)."""
    return min(a[2], b[2]) - max(a[0], b[0]), min(a[3], b[3]) - max(a[1], b[1])


def inside(box, outer) -> bool:
    return (
        box[0] >= outer[0] - SLACK
        and box[1] >= outer[1] - SLACK
        and box[2] <= outer[2] + SLACK
        and box[3] <= outer[3] + SLACK
    )


def assert_apart(boxes: list[tuple[str, list[float]]]) -> None:
    for i, (a, box_a) in enumerate(boxes):
        for b, box_b in boxes[i + 1 :]:
            w, h = overlap(box_a, box_b)
            assert w <= SLACK or h <= SLACK, (a, box_a, b, box_b)


def open_study(page, server) -> None:
    page.goto(f"{server.url}/study.html?id={server.study_id}")
    page.wait_for_selector("body[data-ready]", timeout=60_000)


def test_every_robustness_x_title_lies_inside_the_chart(sized_page, server):
    open_study(sized_page, server)
    got = sized_page.evaluate(
        f"""() => {{
          const rect = {RECT};
          const node = document.getElementById('robustness');
          return {{chart: rect(node), titles: [...node.querySelectorAll('[class^="g-x"][class$="title"] text')]
            .map((t) => [t.textContent, rect(t)])}};
        }}"""
    )
    assert got["titles"], "no x-axis title drawn"
    for text, box in got["titles"]:
        assert inside(box, got["chart"]), (text, box, got["chart"])


def test_the_scatter_matrix_texts_do_not_overprint_on_a_phone(phone_page, server):
    open_study(phone_page, server)
    got = phone_page.evaluate(
        """() => {
          const canvas = document.querySelector('#splom canvas');
          return {size: [0, 0, canvas.clientWidth, canvas.clientHeight], label: canvas.getAttribute('aria-label'),
            boxes: canvas.labelBoxes.map((b) => [b.text, b.box])};
        }"""
    )
    boxes = [(text, box) for text, box in got["boxes"]]
    assert len(boxes) > 4
    for text, box in boxes:
        assert inside(box, got["size"]), (text, box)
    assert_apart(boxes)
    # A cut title keeps its full name in the canvas's label.
    assert any(text.endswith("…") for text, _ in boxes)
    assert "Chassis kinetic energy (RMS over sweep) MEAN [mJ]" in got["label"]  # in full


def test_load_case_labels_fit_and_lmax_marks_fit_their_bar_groups(sized_page, server):
    sized_page.goto(f"{server.url}/design.html?study={server.study_id}&k=0")
    sized_page.wait_for_selector("body[data-ready]", timeout=60_000)
    got = sized_page.evaluate(
        f"""() => {{
          const rect = {RECT};
          const node = document.getElementById('loadcases');
          const ticks = [...node.querySelectorAll('.xtick text')].map((t) => [t.textContent, rect(t)]);
          const bars = [...node.querySelectorAll('.barlayer .trace')].map((t) => [...t.querySelectorAll('.point')].map(rect));
          const marks = [...node.querySelectorAll('.shapelayer path')].map(rect);
          return {{chart: rect(node), ticks, bars, marks}};
        }}"""
    )
    ticks = got["ticks"]
    assert len(ticks) == 8, ticks
    for text, box in ticks:
        assert inside(box, got["chart"]), (text, box, got["chart"])
    assert_apart(ticks)
    # Bar group i: the union of every load case's bar i.
    groups = []
    for i in range(len(ticks)):
        drawn = [bars[i] for bars in got["bars"] if bars[i][2] > bars[i][0]]
        groups.append((min(b[0] for b in drawn), max(b[2] for b in drawn)))
    assert len(got["marks"]) == len(groups)
    for mark, (left, right) in zip(got["marks"], groups, strict=True):
        assert mark[2] - mark[0] <= right - left + SLACK, (mark, left, right)
