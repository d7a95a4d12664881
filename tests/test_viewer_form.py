"""The studies page's study fields (name, search, population, generations, samples, seed)
above the JSON editor, and the list's word for a study in its final re-evaluation, in
Debian's Chromium (headless, python playwright) against a real server (uvicorn on a free
port, temporary SQLite, no worker: a submitted study stays queued).

Without /usr/bin/chromium (or the playwright package) these tests skip, unless
MOUNTOPT_REQUIRE_BROWSER=1 (CI), when they fail.
"""

from __future__ import annotations

import copy
import json
from pathlib import Path

import pytest

from .browser_support import browser, page, pytestmark  # noqa: F401 (fixtures)
from .viewer_server import FakeStudy, serve_for_module

ROOT = Path(__file__).resolve().parent.parent
EXAMPLE = json.loads((ROOT / "examples" / "robust-study.json").read_text())
FIELDS = ["#f-name", "#f-search", "#f-population", "#f-generations", "#f-samples", "#f-seed"]


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    yield from serve_for_module(tmp_path_factory, "viewer-form")


def open_home(page, server):
    page.goto(server.url + "/")
    page.wait_for_selector("body[data-ready]")
    page.wait_for_selector("#example option[value='robust-study.json']", state="attached")


def load_example(page):
    page.select_option("#example", "robust-study.json")
    page.click("#load-example")
    page.wait_for_function("document.getElementById('study-json').value.includes('mountopt.study/1')")


def editor_doc(page) -> dict:
    return json.loads(page.input_value("#study-json"))


def fields_disabled(page) -> list[bool]:
    return [page.evaluate("(s) => document.querySelector(s).matches(':disabled')", s) for s in FIELDS]


def field_values(page) -> dict[str, str]:
    return {s: page.input_value(s) for s in FIELDS}


def test_the_fields_rewrite_the_json_and_the_study_is_submitted_with_them(page, server):
    open_home(page, server)
    assert all(fields_disabled(page))  # nothing to edit yet
    load_example(page)
    assert not any(fields_disabled(page))
    alg = EXAMPLE["algorithm"]
    assert field_values(page) == {
        "#f-name": EXAMPLE["name"],
        "#f-search": "nsga2",
        "#f-population": str(alg["population"]),
        "#f-generations": str(alg["generations"]),
        "#f-samples": str(EXAMPLE["uncertainty"]["samples"]),
        "#f-seed": str(alg["seed"]),
    }

    page.fill("#f-name", "form-made study")
    page.fill("#f-population", "8")
    page.fill("#f-generations", "2")
    page.fill("#f-samples", "3")
    page.fill("#f-seed", "77")
    page.select_option("#f-search", "surrogates")
    expected = copy.deepcopy(EXAMPLE)
    expected["name"] = "form-made study"
    expected["algorithm"].update(population=8, generations=2, seed=77, surrogate_generations=40)
    expected["uncertainty"]["samples"] = 3
    assert editor_doc(page) == expected  # the rest of the document is as loaded
    # the text is the document at indent 2, as the example menu writes it
    assert page.evaluate(
        "(() => { const t = document.getElementById('study-json').value;"
        " return t === JSON.stringify(JSON.parse(t), null, 2); })()"
    )
    # plain again, and back: plain NSGA-II is said with 0 inner generations, since a study
    # that leaves the key out gets the default, surrogate search (docs/study-file.md)
    page.select_option("#f-search", "nsga2")
    assert editor_doc(page)["algorithm"]["surrogate_generations"] == 0
    page.select_option("#f-search", "surrogates")
    assert editor_doc(page)["algorithm"]["surrogate_generations"] == 40

    before = server.get_json("/api/studies")["total"]
    page.press("#f-seed", "Enter")  # Enter in a field submits nothing
    page.wait_for_timeout(300)
    assert server.get_json("/api/studies")["total"] == before
    page.click("#submit")
    link = page.wait_for_selector("#form-status a[href^='/study.html?id=']", timeout=30_000)
    study_id = int(link.get_attribute("href").split("id=")[1])
    study = server.get_json(f"/api/studies/{study_id}")
    assert (study["name"], study["population"], study["samples"], study["generations_total"]) == (
        "form-made study",
        8,
        3,
        2,
    )
    assert study["algorithm"].startswith("nsga2 with quadratic surrogates (40 inner")
    spec = server.get_json(f"/api/studies/{study_id}/spec")
    assert spec["algorithm"]["seed"] == 77 and spec["algorithm"]["surrogate_generations"] == 40
    server.post_json(f"/api/studies/{study_id}/cancel", {})
    assert page.console.unexpected() == []


def test_editing_the_json_updates_the_fields(page, server):
    open_home(page, server)
    load_example(page)
    doc = copy.deepcopy(EXAMPLE)
    doc["name"] = "typed in the editor"
    doc["algorithm"] = {"name": "nsga2", "population": 24, "generations": 4, "seed": 5, "prescreen": 10}
    doc["uncertainty"]["samples"] = 7
    page.fill("#study-json", json.dumps(doc))  # one line: the fields follow any layout
    assert field_values(page) == {
        "#f-name": "typed in the editor",
        "#f-search": "prescreen",
        "#f-population": "24",
        "#f-generations": "4",
        "#f-samples": "7",
        "#f-seed": "5",
    }
    assert page.evaluate("document.querySelector('#f-search').selectedOptions[0].textContent") == (
        "NSGA-II with 10-fold k-NN pre-screening"
    )
    # the text is not rewritten by an edit of the text itself
    assert page.input_value("#study-json") == json.dumps(doc)
    doc["algorithm"] = {"name": "smsemoa"}  # the rest at the defaults
    page.fill("#study-json", json.dumps(doc, indent=4))
    assert field_values(page)["#f-search"] == "smsemoa"
    assert field_values(page)["#f-population"] == ""
    assert page.get_attribute("#f-population", "placeholder") == "100 (default)"
    # a search the menu has no entry for is said, not replaced
    doc["algorithm"] = {"name": "nsga3", "surrogate_generations": 5}
    page.fill("#study-json", json.dumps(doc))
    assert page.input_value("#f-search") == ""
    assert "none of the searches listed" in page.inner_text("#study-fields-note")
    # a document that names no search gets the default one, the surrogate NSGA-II
    doc["algorithm"] = {"name": "nsga2"}
    page.fill("#study-json", json.dumps(doc))
    assert page.input_value("#f-search") == "surrogates"
    # and a field typed into a document without the section adds it
    del doc["algorithm"]
    page.fill("#study-json", json.dumps(doc))
    assert page.input_value("#f-search") == "surrogates"
    page.fill("#f-generations", "3")
    assert editor_doc(page)["algorithm"] == {"generations": 3}
    assert page.console.unexpected() == []


def test_broken_json_turns_the_fields_off_and_keeps_the_text(page, server):
    open_home(page, server)
    load_example(page)
    broken = page.input_value("#study-json").replace('"population": 360,', '"population": 360,,', 1)
    page.fill("#study-json", broken)
    assert all(fields_disabled(page))
    assert "does not parse" in page.inner_text("#study-fields-note")
    assert page.input_value("#study-json") == broken  # as typed, not rewritten
    page.keyboard.press("End")  # typing on in the editor keeps it as typed too
    page.keyboard.type(" ")
    assert page.input_value("#study-json") == broken + " "
    page.fill("#study-json", "[1, 2]")
    assert all(fields_disabled(page))
    assert "not an object" in page.inner_text("#study-fields-note")
    # fixed: the fields are back with the document's values
    page.fill("#study-json", broken.replace(",,", ",", 1))
    assert not any(fields_disabled(page))
    assert page.inner_text("#study-fields-note") == ""
    assert page.input_value("#f-population") == "360"
    # a field emptied or out of the schema's bounds: said beside the fields
    page.fill("#f-population", "")
    assert editor_doc(page)["algorithm"]["population"] == 360  # nothing a number could hold: kept
    assert "Population: enter a whole number from 4 to 100,000" in page.inner_text("#study-fields-note")
    page.fill("#f-population", "2")
    assert editor_doc(page)["algorithm"]["population"] == 2
    assert page.get_attribute("#f-population", "aria-invalid") == "true"
    refused = "Population: must be a whole number from 4 to 100,000; Validate and Submit will refuse 2"
    assert refused in page.inner_text("#study-fields-note")
    assert [page.get_attribute("#f-population", a) for a in ("min", "max")] == ["4", "100000"]
    assert page.inner_text("label[for=f-population]").startswith("Population (designs per generation)")
    assert page.console.unexpected() == []


def test_the_list_says_when_a_study_re_evaluates_its_front(page, server):
    done = FakeStudy(server.storage, population=8, generations=2, seed=1)
    done.record(1)
    done.record(2)  # every generation stored, still running: the final re-evaluation
    midway = FakeStudy(server.storage, population=8, generations=2, seed=2)
    midway.record(1)
    try:
        items = {s["id"]: s for s in server.get_json("/api/studies?limit=1000")["items"]}
        assert items[done.id]["status"] == "running"
        assert items[done.id]["generations_done"] == items[done.id]["generations_total"] == 2
        open_home(page, server)
        row = page.wait_for_selector(f"#studies tbody tr[data-id='{done.id}']")
        progress = row.query_selector("td:nth-child(4)").inner_text()
        assert "re-evaluating the front" in progress and "2/2 gen" in progress
        assert "ETA" not in progress and "%" not in progress
        other = page.inner_text(f"#studies tbody tr[data-id='{midway.id}'] td:nth-child(4)")
        assert "re-evaluating" not in other and "1/2 gen · 50 %" in other
    finally:
        done.end("cancelled")
        midway.end("cancelled")
    # ended there: no longer re-evaluating
    page.click("#refresh")
    page.wait_for_selector(f"#studies tbody tr[data-id='{done.id}'][data-status='cancelled']")
    assert "re-evaluating" not in page.inner_text(f"#studies tbody tr[data-id='{done.id}']")
    assert page.console.unexpected() == []
