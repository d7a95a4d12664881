"""The design page's 3D mount layout (app/web/js/design/layout3d.js) in headless Chromium
against a real server (tests/viewer_server.py), on a desktop (1440×900) and a phone
(390×844): each axis title is drawn whole inside the scene, the tick labels of an axis do not
overprint each other, and the legend sits beside or under the scene, not over it.

Plotly draws a 3D scene's titles and ticks in WebGL, not in the DOM: a title's pixels are
found as the difference between the chart with and without it, and the tick labels are
placed by projecting them with the scene's own camera matrices.
"""

from __future__ import annotations

import base64

import pytest

from .browser_support import browser, pytestmark, sized_page  # noqa: F401 (fixtures)
from .browser_support import study_server as server  # noqa: F401 (fixture)
from .viewer_boxes import RECT

TITLES = {"xaxis": "x forward [mm]", "yaxis": "y left [mm]", "zaxis": "z up [mm]"}
TICK_FONT_PX = 10
CHAR_PX = 0.6 * TICK_FONT_PX  # the width of a digit or minus sign of the tick font, about


def open_layout(page, server, query: str = "k=0") -> None:
    page.goto(f"{server.url}/design.html?study={server.study_id}&{query}")
    page.wait_for_selector("body[data-ready]", timeout=60_000)
    page.wait_for_function("document.getElementById('layout3d')._fullLayout?.scene?._scene", timeout=30_000)
    page.evaluate("document.getElementById('layout3d').scrollIntoView({block: 'start'})")
    page.wait_for_timeout(300)  # the scene draws on the next animation frames


def boxes(page) -> dict:
    """The chart's, the scene's and the legend's boxes in the page (left, top, right, bottom)."""
    return page.evaluate(
        f"""(() => {{
        const gd = document.getElementById('layout3d'), r = {RECT};
        return {{chart: r(gd), scene: r(gd._fullLayout.scene._scene.container), legend: r(gd.querySelector('.legend'))}};
    }})()"""
    )


def png(page) -> str:
    return base64.b64encode(page.locator("#layout3d").screenshot()).decode()


# The box (left, top, right, bottom, in px of the chart) of the pixels that differ between two
# screenshots of the chart, or None.
DIFF_BOX = """async ([a, b]) => {
  const read = async (b64) => {
    const img = await createImageBitmap(await (await fetch('data:image/png;base64,' + b64)).blob());
    const c = new OffscreenCanvas(img.width, img.height), g = c.getContext('2d');
    g.drawImage(img, 0, 0);
    return g.getImageData(0, 0, img.width, img.height);
  };
  const [p, q] = [await read(a), await read(b)];
  let box = null;
  for (let y = 0; y < p.height; y++) for (let x = 0; x < p.width; x++) {
    const i = 4 * (y * p.width + x);
    if (Math.abs(p.data[i] - q.data[i]) + Math.abs(p.data[i + 1] - q.data[i + 1]) + Math.abs(p.data[i + 2] - q.data[i + 2]) < 60) continue;
    box = box ? [Math.min(box[0], x), Math.min(box[1], y), Math.max(box[2], x), Math.max(box[3], y)] : [x, y, x, y];
  }
  return box;
}"""


def title_box(page, axis: str) -> list[int] | None:
    """Where the axis title's pixels are: the chart with it against the chart without it
    (the scene redraws on a later animation frame: a busy machine may take a while)."""
    shown = png(page)
    page.evaluate(f"Plotly.relayout('layout3d', {{'scene.{axis}.title.text': ''}})")
    box = None
    for _ in range(20):
        page.wait_for_timeout(250)
        box = page.evaluate(DIFF_BOX, [shown, png(page)])
        if box is not None:
            break
    page.evaluate(f"Plotly.relayout('layout3d', {{'scene.{axis}.title.text': '{TITLES[axis]}'}})")
    for _ in range(20):  # back as it was before the next title is looked at
        page.wait_for_timeout(250)
        if page.evaluate(DIFF_BOX, [shown, png(page)]) is None:
            break
    return box


def test_each_axis_title_is_drawn_whole_inside_the_scene(sized_page, server):
    page = sized_page
    open_layout(page, server)
    titles = page.evaluate(
        "['xaxis', 'yaxis', 'zaxis'].map((a) => document.getElementById('layout3d').layout.scene[a].title.text)"
    )
    assert titles == list(TITLES.values())
    b = boxes(page)
    left, top = b["chart"][0], b["chart"][1]
    scene = [b["scene"][0] - left, b["scene"][1] - top, b["scene"][2] - left, b["scene"][3] - top]
    for axis in TITLES:
        box = title_box(page, axis)
        assert box is not None, f"{axis}: no title drawn"
        # a title cut at the scene's edge ("m]") has its pixels up to that edge
        assert box[0] > scene[0] + 2 and box[1] > scene[1] + 2, (axis, box, scene)
        assert box[2] < scene[2] - 2 and box[3] < scene[3] - 2, (axis, box, scene)
        # and the whole text, not a part of it: about as wide or high as its characters
        assert max(box[2] - box[0], box[3] - box[1]) >= 0.5 * 7 * len(TITLES[axis]), (axis, box)
    assert page.errors == []


def test_the_tick_labels_of_an_axis_do_not_overprint(sized_page, server):
    page = sized_page
    open_layout(page, server)
    axes = page.evaluate(
        """(() => {
        const s = document.getElementById('layout3d')._fullLayout.scene._scene, g = s.glplot;
        const { model, view, projection } = g.cameraParams;
        const mul = (m, v) => [0, 1, 2, 3].map((r) => m[r] * v[0] + m[4 + r] * v[1] + m[8 + r] * v[2] + m[12 + r] * v[3]);
        const box = s.container.getBoundingClientRect();
        const px = (p) => { const c = mul(projection, mul(view, mul(model, [...p, 1])));
          return [(c[0] / c[3] + 1) / 2 * box.width, (1 - c[1] / c[3]) / 2 * box.height]; };
        // a tick on the axis's edge at the low ends of the other two: its labels keep these offsets
        return g.axes.ticks.map((ticks, a) => ticks.map((t) => {
          const p = g.bounds[0].slice(); p[a] = t.x; return { text: t.text, at: px(p) }; }));
    })()"""
    )
    for name, ticks in zip("xyz", axes):
        assert len(ticks) >= 2, f"{name}: {[t['text'] for t in ticks]}"
        for a, b in zip(ticks, ticks[1:]):
            dx, dy = abs(a["at"][0] - b["at"][0]), abs(a["at"][1] - b["at"][1])
            # two horizontal labels clear each other across the screen, or are a line apart
            width = CHAR_PX * (len(a["text"]) + len(b["text"])) / 2 + 2
            assert dx >= width or dy >= TICK_FONT_PX, (name, a, b)
    assert page.errors == []


@pytest.mark.parametrize("query", ["k=0", "k=0&vs=1"])
def test_the_legend_is_beside_or_under_the_scene(sized_page, server, query):
    page = sized_page
    open_layout(page, server, query)
    b = boxes(page)
    legend, scene, chart = b["legend"], b["scene"], b["chart"]
    assert legend[0] >= chart[0] - 1 and legend[1] >= chart[1] - 1, b
    apart = legend[0] >= scene[2] or legend[2] <= scene[0] or legend[1] >= scene[3] or legend[3] <= scene[1]
    assert apart, b
    if page.viewport_size["width"] < 600:
        assert legend[1] >= scene[3]  # a phone: under the scene, which keeps the card's width
        assert scene[2] - scene[0] >= 0.95 * (chart[2] - chart[0])
    assert page.errors == []
