"""Front exploration on the study page: hovering a Pareto table row rings its point in the
scatter and the MEAN/STDV charts, hovering a diamond marks its row, and a box selection on
the scatter filters the table like the parallel-coordinates brushing (Clear restores it).

Playwright headless Chromium against a real server (tests/viewer_server.py); skips without
the browser unless MOUNTOPT_REQUIRE_BROWSER=1 (tests/browser_support.py).
"""

from __future__ import annotations

import pytest

from .browser_support import browser, page, pytestmark  # noqa: F401 (fixtures)
from .viewer_server import run_small_study, serve_for_module


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    for srv in serve_for_module(tmp_path_factory, "viewer-select"):
        srv.study_id = run_small_study(srv, population=16, generations=3, samples=6)
        yield srv


def open_study(page, server) -> None:
    page.goto(f"{server.url}/study.html?id={server.study_id}")
    page.wait_for_selector("body[data-ready]", timeout=60_000)
    assert page.get_attribute("body", "data-ready") == "1", page.inner_text("#summary")


def chart_trace(page, chart: str, name: str) -> list[dict]:
    """Every trace of that name in a chart, its x and y."""
    return page.evaluate(
        """([id, name]) => document.getElementById(id).data.filter((d) => d.name === name)
            .map((t) => ({x: Array.from(t.x || []), y: Array.from(t.y || [])}))""",
        [chart, name],
    )


def diamond_pixel(page, index: int) -> list[float]:
    """The page position of Pareto diamond ``index`` (as tests/test_viewer.py clicks one)."""
    return page.evaluate(
        """(i) => {
        const gd = document.getElementById('scatter');
        const t = gd.data.find((d) => d.name === 'Pareto designs');
        const L = gd._fullLayout, box = gd.getBoundingClientRect();
        return [box.left + L.xaxis._offset + L.xaxis.d2p(t.x[i]), box.top + L.yaxis._offset + L.yaxis.d2p(t.y[i])];
    }""",
        index,
    )


def pareto_ks(page) -> list[int]:
    """The Pareto k of each diamond, in the trace's order (its tooltip names it)."""
    return page.evaluate("""() => window.__viewer.scatter.maps[2].map((hit) => hit.k)""")


def table_ks(page) -> list[int]:
    return page.eval_on_selector_all("#pareto-table tbody tr", "trs => trs.map((tr) => Number(tr.dataset.k))")


def test_hovering_a_table_row_rings_its_point_in_the_scatter_and_the_robustness_charts(page, server):
    open_study(page, server)
    assert chart_trace(page, "scatter", "Highlighted design")[0]["x"] == []
    pareto = chart_trace(page, "scatter", "Pareto designs")[0]
    ks = pareto_ks(page)
    k = table_ks(page)[1]
    j = ks.index(k)
    page.hover(f"#pareto-table tbody tr[data-k='{k}'] td:nth-child(3)")
    ring = chart_trace(page, "scatter", "Highlighted design")[0]
    assert ring["x"] == pytest.approx([pareto["x"][j]]) and ring["y"] == pytest.approx([pareto["y"][j]])
    # the MEAN/STDV charts: one ring per chart, on the Pareto design's diamond there
    rob_pareto = chart_trace(page, "robustness", "Pareto designs")
    rings = chart_trace(page, "robustness", "Highlighted design")
    assert rings and len(rings) == len(rob_pareto)
    r = page.evaluate("(k) => Array.from(window.__viewer.data.paretoCols.k).indexOf(k)", k)
    for ring, dia in zip(rings, rob_pareto):
        assert ring["x"] == pytest.approx([dia["x"][r]]) and ring["y"] == pytest.approx([dia["y"][r]])
    # leaving the table removes the rings
    page.mouse.move(5, 5)
    assert chart_trace(page, "scatter", "Highlighted design")[0]["x"] == []
    assert all(r["x"] == [] for r in chart_trace(page, "robustness", "Highlighted design"))
    assert page.console.unexpected() == []


def test_hovering_a_diamond_marks_its_table_row(page, server):
    open_study(page, server)
    ks = pareto_ks(page)
    j = len(ks) - 1
    x, y = diamond_pixel(page, j)
    page.mouse.move(x - 30, y - 30)
    page.mouse.move(x, y, steps=4)
    page.wait_for_selector("#pareto-table tbody tr.hovered", timeout=5_000)
    marked = page.eval_on_selector_all("#pareto-table tbody tr.hovered", "trs => trs.map((tr) => Number(tr.dataset.k))")
    assert marked == [ks[j]]
    # the row is in sight in the table's scroll box
    inside = page.evaluate(
        """() => {
        const row = document.querySelector('#pareto-table tbody tr.hovered');
        const b = row.closest('.scroll').getBoundingClientRect(), r = row.getBoundingClientRect();
        return r.top >= b.top - 1 && r.bottom <= b.bottom + 1;
    }"""
    )
    assert inside
    page.mouse.move(5, 5)
    page.wait_for_function("!document.querySelector('#pareto-table tbody tr.hovered')", timeout=5_000)
    assert page.console.unexpected() == []


def test_a_box_selection_on_the_scatter_filters_the_table_and_clear_restores_it(page, server):
    open_study(page, server)
    ks = pareto_ks(page)
    assert len(ks) >= 3
    everything = sorted(table_ks(page))
    assert page.is_disabled("#clear-brush")
    # the modebar's box select, then a real drag around two diamonds
    page.hover("#scatter")
    page.click("#scatter .modebar-btn[data-attr='dragmode'][data-val='select']")
    pts = [diamond_pixel(page, j) for j in range(len(ks))]
    a, b = 0, 1
    x0, x1 = min(pts[a][0], pts[b][0]) - 6, max(pts[a][0], pts[b][0]) + 6
    y0, y1 = min(pts[a][1], pts[b][1]) - 6, max(pts[a][1], pts[b][1]) + 6
    inside = sorted(ks[j] for j, (x, y) in enumerate(pts) if x0 <= x <= x1 and y0 <= y <= y1)
    assert ks[a] in inside and ks[b] in inside
    page.mouse.move(x0, y0)
    page.mouse.down()
    page.mouse.move((x0 + x1) / 2, (y0 + y1) / 2, steps=5)
    page.mouse.move(x1, y1, steps=5)
    page.mouse.up()
    page.wait_for_function("window.__viewer.selection !== null", timeout=10_000)
    page.wait_for_function(
        f"document.querySelectorAll('#pareto-table tbody tr').length === {len(inside)}", timeout=10_000
    )
    assert sorted(table_ks(page)) == inside
    n = page.evaluate("window.__viewer.selection.designs")
    status = page.inner_text("#brush-status")
    assert f"selected on the scatter: {n} design" in status
    assert f"{len(inside)} of {len(ks)} Pareto designs" in status
    # the MEAN/STDV charts show the selected Pareto designs only
    assert all(len(t["x"]) == len(inside) for t in chart_trace(page, "robustness", "Pareto designs"))
    # the scatter keeps every point (the selected ones as Plotly's selection)
    assert len(chart_trace(page, "scatter", "Pareto designs")[0]["x"]) == len(ks)
    # Clear restores all
    page.click("#clear-brush")
    page.wait_for_function(
        f"document.querySelectorAll('#pareto-table tbody tr').length === {len(everything)}", timeout=10_000
    )
    assert sorted(table_ks(page)) == everything
    assert page.inner_text("#brush-status").strip() == ""
    assert page.evaluate("window.__viewer.selection") is None
    selected = page.evaluate("document.getElementById('scatter').data.map((t) => t.selectedpoints ?? null)")
    assert all(s is None for s in selected)
    assert page.console.unexpected() == []


def test_deselecting_on_the_scatter_clears_the_selection(page, server):
    open_study(page, server)
    ks = pareto_ks(page)
    page.evaluate(
        """() => {
        const gd = document.getElementById('scatter');
        const n = gd.data.findIndex((d) => d.name === 'Pareto designs');
        gd.emit('plotly_selected', {points: [{curveNumber: n, pointIndex: 0}, {curveNumber: n, pointIndex: 2}]});
    }"""
    )
    page.wait_for_function("document.querySelectorAll('#pareto-table tbody tr').length === 2", timeout=10_000)
    assert sorted(table_ks(page)) == sorted([ks[0], ks[2]])
    assert "selected on the scatter: 2 designs" in page.inner_text("#brush-status")
    page.evaluate("document.getElementById('scatter').emit('plotly_deselect', null)")
    page.wait_for_function(f"document.querySelectorAll('#pareto-table tbody tr').length === {len(ks)}", timeout=10_000)
    assert page.inner_text("#brush-status").strip() == ""
    assert page.console.unexpected() == []
