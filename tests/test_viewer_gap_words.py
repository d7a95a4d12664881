"""The model-gap page's words (app/web/gap.js, app/web/js/units.js GAP_PARAMETERS) in headless
Chromium against a real server (tests/viewer_server.py): the verdict is a sentence that names
the mount and gives the main quantity in display units; ΔBIC, χ² and the other statistics sit
in the details block; the parameter tables show names in words and display units, and a
value that is zero to its precision as 0 (never "4.7e-22 kg").
"""

from __future__ import annotations

import re

import pytest

from .browser_support import browser, page, pytestmark  # noqa: F401 (fixtures)
from .viewer_server import finished_gap_run, serve_for_module

SNAKE = re.compile(r"[a-z]+_[a-z_]+")
TINY = re.compile(r"e-\d")


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    yield from serve_for_module(tmp_path_factory, "gap-words", workers=1, worker_poll_s=0.1)


@pytest.fixture(scope="module")
def bracket(server):
    return finished_gap_run(server, "bracket", timeout_s=180)


@pytest.fixture(scope="module")
def hydraulic(server):
    return finished_gap_run(server, "hydraulic", timeout_s=180)


def open_run(page, server, run_id: str) -> str:
    page.goto(f"{server.url}/gap.html?run={run_id}")
    page.wait_for_selector("#verdict[data-verdict]", timeout=60_000)
    return page.inner_text("#verdict")


def number_before(text: str, unit: str) -> float:
    m = re.search(r"(-?[\d.]+(?:e[+-]?\d+)?) " + re.escape(unit), text)
    assert m, f"no value in {unit} in {text!r}"
    return float(m.group(1))


def visible_text_outside_details(page) -> str:
    """The result's text without the details blocks (which hold the statistics)."""
    return page.evaluate(
        "(() => { const r = document.getElementById('result').cloneNode(true);"
        " r.querySelectorAll('details').forEach((d) => d.remove()); return r.textContent; })()"
    )


def parameter_rows(page) -> list[list[str]]:
    return page.eval_on_selector_all(
        "#effects table tr",
        "rs => rs.slice(1).filter((r) => r.cells[0].tagName === 'TD').map((r) => [...r.cells].map((c) => c.innerText))",
    )


def check_words(page, report: dict) -> None:
    outside = visible_text_outside_details(page)
    assert "ΔBIC" not in outside and "χ²" not in outside.split("Gap per channel")[0]
    details = page.text_content("#gap-details")
    assert "ΔBIC" in details and "Reduced χ²" in details
    assert page.is_visible("#gap-details summary")
    rows = parameter_rows(page)
    assert rows, "no parameter table"
    names = [r[0] for r in rows]
    assert not [n for n in names if SNAKE.search(n)], names
    table = page.inner_text("#effects")
    assert not TINY.search(table), table


def test_a_bracket_is_named_in_a_sentence_with_its_stiffness_in_n_per_mm(page, server, bracket):
    run_id, report = bracket
    first = report["effects"][0]
    assert report["verdict"] == "effect" and first["type"] == "bracket_compliance" and first["mount"] == "LHM"
    sentence = open_run(page, server, run_id)
    assert not sentence.startswith("Verdict") and "ΔBIC" not in sentence
    assert sentence.startswith("LHM ") and "bracket" in sentence
    assert number_before(sentence, "N/mm") == pytest.approx(first["main"]["value"] * 1e-3, rel=1e-3)
    check_words(page, report)
    rows = {r[0]: r for r in parameter_rows(page)}
    assert rows["bracket stiffness"][1:2] and rows["bracket stiffness"][3] == "N/mm"
    assert float(rows["bracket stiffness"][1]) == pytest.approx(
        first["parameters"]["stiffness"]["value"] * 1e-3, rel=1e-3
    )
    # the example's bracket (1e6 N/m, no loss, no node mass) is named in the lossless variant,
    # whose only parameter is the stiffness; zero values shown as 0: the hydromount test
    assert set(first["parameters"]) == {"stiffness"} and list(rows) == ["bracket stiffness"]
    assert page.console.unexpected() == []


def test_a_hydromount_is_named_with_its_fluid_resonance_in_hz(page, server, hydraulic):
    run_id, report = hydraulic
    first = report["effects"][0]
    assert first["type"] == "hydraulic_mount" and first["mount"] == "RHM"
    sentence = open_run(page, server, run_id)
    assert sentence.startswith("RHM behaves as a hydromount along w")
    assert number_before(sentence, "Hz") == pytest.approx(first["main"]["value"], rel=1e-2)
    check_words(page, report)
    rows = {r[0]: r for r in parameter_rows(page)}
    assert rows["chamber stiffness"][3] == "N/mm"
    assert float(rows["chamber stiffness"][1]) == pytest.approx(
        first["parameters"]["chamber_stiffness"]["value"] * 1e-3, rel=1e-3
    )
    assert rows["chamber loss angle"][1] == "0" and rows["chamber loss angle"][3] == "°"
    assert page.console.unexpected() == []


def test_the_page_shows_the_reports_own_sentence(page, server, bracket, hydraulic):
    """The page shows the verdict sentence of solver/gap/report.py (GET /api/gap/{id}
    verdict_sentence), the one report.html leads with (its words: tests/test_gap_verdict_words.py)."""
    from solver.gap.report import render_html, verdict_sentence

    for run_id, report in (bracket, hydraulic):
        said = open_run(page, server, run_id)
        assert said == verdict_sentence(report)
        assert f"<p class='verdict'>{said}</p>" in render_html(report)
    assert page.console.unexpected() == []
