"""Bounding boxes of what the viewer draws, for the layout tests: page pixels as
[left, top, right, bottom] lists, measured in the browser with getBoundingClientRect.

``chart_boxes(page, id)`` gives a Plotly chart's plot areas (each cartesian subplot's drag
rectangle, a polar chart's background), its legend and its mode bar (app/web/js/charts/plot.js
chartBoxes measures the same); ``assert_clear`` checks that neither legend nor mode bar
covers a plot area, nor each other.
"""

from __future__ import annotations

# A JS function: an element's box [left, top, right, bottom].
RECT = "(e) => { const b = e.getBoundingClientRect(); return [b.left, b.top, b.right, b.bottom]; }"

CHART_BOXES = f"""(id) => {{
  const node = document.getElementById(id), rect = {RECT};
  const areas = [...node.querySelectorAll('.nsewdrag, .polarlayer .plotbg path')].map(rect).filter((b) => b[2] > b[0] && b[3] > b[1]);
  const legend = node.querySelector('.legend'), modebar = node.querySelector('.modebar');
  return {{areas, legend: legend ? rect(legend) : null, modebar: modebar ? rect(modebar) : null}};
}}"""


def overlap(a, b) -> float:  # noqa: ANN001
    """The area (px²) two boxes [left, top, right, bottom] share."""
    w = min(a[2], b[2]) - max(a[0], b[0])
    h = min(a[3], b[3]) - max(a[1], b[1])
    return max(w, 0.0) * max(h, 0.0)


def chart_boxes(page, chart: str) -> dict:  # noqa: ANN001
    """{areas: [box, ...], legend: box | None, modebar: box | None} of the chart with id ``chart``."""
    return page.evaluate(CHART_BOXES, chart)


def assert_clear(page, charts) -> None:  # noqa: ANN001
    """Every chart of ``charts`` (ids) has a plot area, and its legend and mode bar (if any)
    cover no plot area of it and not each other (less than 1 px² in common)."""
    for chart in charts:
        boxes = chart_boxes(page, chart)
        assert boxes["areas"], f"{chart}: no plot area drawn"
        for name in ("legend", "modebar"):
            box = boxes[name]
            if box is None:
                continue
            for area in boxes["areas"]:
                assert overlap(box, area) < 1.0, (chart, name, box, area)
        if boxes["legend"] and boxes["modebar"]:
            assert overlap(boxes["legend"], boxes["modebar"]) < 1.0, (chart, boxes)
