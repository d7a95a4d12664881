"""The mountopt.measurement/1 file: good files parse, every bad field gets one "path: reason"."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import numpy as np
import pytest

from solver.gap.measurement import MAX_CHANNELS, MeasurementFileError, load_measurement_file, parse_measurement

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"


@pytest.fixture(scope="module")
def good() -> dict:
    return json.loads((EXAMPLES / "measurement-compact-inertia.json").read_text())


def errors_of(data, **kw) -> list[str]:
    with pytest.raises(MeasurementFileError) as info:
        parse_measurement(data, **kw)
    return info.value.errors


def test_examples_parse():
    for path in sorted(EXAMPLES.glob("measurement-*.json")):
        m = load_measurement_file(path)
        assert len(m.channels) >= 12 and len(m.rpm) == 61
        assert m.system_source.endswith("fwd-diesel-i4.json")


def test_inline_system_and_point_may_be_a_mount(good):
    data = copy.deepcopy(good)
    data["system"] = json.loads((EXAMPLES / "fwd-diesel-i4.json").read_text())
    m = parse_measurement(data)
    assert m.system_source == "inline"
    ch = m.channels[0]
    assert ch.spec.location == "LHM" and ch.mount == "LHM" and ch.group == "powertrain"


def test_system_resolved_beside_the_file_first(tmp_path, good):
    system = json.loads((EXAMPLES / "fwd-diesel-i4.json").read_text())
    system["name"] = "local copy"
    (tmp_path / "fwd-diesel-i4.json").write_text(json.dumps(system))
    (tmp_path / "m.json").write_text(json.dumps(good))
    assert load_measurement_file(tmp_path / "m.json").system.name == "local copy"


@pytest.mark.parametrize(
    "mutate, expected",
    [
        (lambda d: d.update(format="mountopt.measurement/2"), "format: must be 'mountopt.measurement/1'"),
        (lambda d: d["sweep"].update(order=1), "sweep.order: must be 2"),
        (lambda d: d["sweep"]["rpm"].reverse(), "sweep.rpm: must be strictly increasing"),
        (lambda d: d["sweep"]["rpm"].__setitem__(3, -5.0), "sweep.rpm[3]: must be > 0"),
        (lambda d: d["channels"][1]["re"].pop(), "channels[1].re: must have one value per rpm (61, got 60)"),
        (lambda d: d["channels"][1]["im"].__setitem__(4, float("nan")), "channels[1].im[4]: must be a finite number"),
        (
            lambda d: d["channels"][2].update(re=[0.0] * 61, im=[0.0] * 61),
            "channels[2].re: every value is 0, which no sensor with noise measures (a dead or unconnected channel?): "
            "leave the channel out",
        ),
        (lambda d: d["channels"][1]["im"].__setitem__(4, "1.0"), "channels[1].im[4]: must be a number"),
        (lambda d: d["channels"][0].update(point="NOWHERE"), "channels[0].point: no point or mount 'NOWHERE'"),
        (lambda d: d["channels"][0].update(direction="q"), "channels[0].direction: must be 'x', 'y' or 'z'"),
        (
            lambda d: d["channels"][0].update(quantity="velocity"),
            "channels[0].quantity: must be 'acceleration' or 'mount_force'",
        ),
        (lambda d: d["channels"][2].update(mount="XYZ"), "channels[2].mount: no mount 'XYZ'"),
        (lambda d: d["channels"][8].update(axis="w"), "channels[8].axis: mount LTR is a rod: only 'axial'"),
        (lambda d: d["channels"][2].update(axis="axial"), "channels[2].axis: mount LHM is a rubber mount"),
        (lambda d: d["channels"][2].pop("axis"), "channels[2].axis: field required for a mount_force channel"),
        (lambda d: d["channels"][0].update(axis="u"), "channels[0].axis: not allowed for an acceleration channel"),
        (lambda d: d["channels"][0].pop("im"), "channels[0].im: field required (re[] and im[] go together)"),
        (
            lambda d: d["channels"][0].update(magnitude=[1.0] * 61),
            "channels[0].magnitude: give either re[] and im[] or magnitude[], not both",
        ),
        (
            lambda d: (d["channels"][0].pop("re"), d["channels"][0].pop("im")),
            "channels[0].re: field required (give re[] and im[], or magnitude[])",
        ),
        (lambda d: d["channels"][0].update(noise_std=0.0), "channels[0].noise_std: must be > 0"),
        (
            lambda d: d["channels"][0].update(noise_std=[1.0] * 5),
            "channels[0].noise_std: must be a number or one value per rpm",
        ),
        # beyond the physical ranges the residuals value/σ overflow χ² (the run then failed in the
        # worker, or its report could not be drawn, before 2026-12-17)
        (
            lambda d: d["channels"][1].update(noise_std=1e-300),
            "channels[1].noise_std: 1e-300 is outside the physical range [1e-12, 1e+09]",
        ),
        (
            lambda d: d["channels"][1]["re"].__setitem__(7, 1e300),
            "channels[1].re: values up to 1e+300 are not a measured phasor",
        ),
        (lambda d: d["channels"][3].update(name=d["channels"][0]["name"]), "channels[3].name: duplicate name"),
        (lambda d: d["channels"][0].update(colour="red"), "channels[0].colour: unknown field"),
        (lambda d: d.update(channels=[]), "channels: at least one channel is required"),
        (
            lambda d: d.update(channels=[d["channels"][0]] * (MAX_CHANNELS + 1)),
            f"channels: too many channels: {MAX_CHANNELS + 1}",
        ),
        (lambda d: d["sweep"].update(rpm=[600.0] * 5000), "sweep.rpm: too many values: 5000"),
        (lambda d: d.update(system="no-such-system.json"), "system: no system file 'no-such-system.json'"),
        (lambda d: d.update(system=42), "system: must be a system object or the file name of one"),
        (lambda d: d.pop("sweep"), "sweep: field required"),
    ],
)
def test_each_bad_field_has_its_line(good, mutate, expected):
    data = copy.deepcopy(good)
    mutate(data)
    lines = errors_of(data)
    assert any(line.startswith(expected) for line in lines), lines
    assert all(": " in line for line in lines)


def test_every_problem_is_reported_at_once(good):
    data = copy.deepcopy(good)
    data["channels"][0]["point"] = "NOWHERE"
    data["channels"][1]["re"] = data["channels"][1]["re"][:10]
    data["channels"][2]["noise_std"] = -1.0
    lines = errors_of(data)
    assert len(lines) == 3
    assert [line.split(":")[0] for line in lines] == ["channels[0].point", "channels[1].re", "channels[2].noise_std"]


def test_inline_system_errors_carry_the_system_prefix(good):
    data = copy.deepcopy(good)
    data["system"] = json.loads((EXAMPLES / "fwd-diesel-i4.json").read_text())
    data["system"]["powertrain"]["mass"] = -3
    assert errors_of(data) == ["system.powertrain.mass: must be > 0 (got -3)"]


def test_a_named_system_file_keeps_its_field_paths(good):
    """Errors inside a system file named by the measurement start with the field (the API's
    422 splits them into path and reason)."""
    data = copy.deepcopy(good)
    data["system"] = "robust-study.json"  # a study, not a system
    lines = errors_of(data, allow_paths=False)
    assert lines[0].startswith("system.format: ") and lines[0].endswith(" (in robust-study.json)"), lines


def test_api_mode_refuses_paths(good):
    data = copy.deepcopy(good)
    data["system"] = "../examples/fwd-diesel-i4.json"
    assert errors_of(data, allow_paths=False) == [
        "system: '../examples/fwd-diesel-i4.json' must be a shipped example name or an inline system"
    ]
    data["system"] = "fwd-diesel-i4.json"
    assert parse_measurement(data, allow_paths=False).system.name


def test_file_level_errors(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text("{ not json")
    with pytest.raises(MeasurementFileError) as info:
        load_measurement_file(bad)
    assert info.value.errors[0].startswith("line 1 column 3: invalid JSON")
    with pytest.raises(MeasurementFileError) as info:
        load_measurement_file(tmp_path / "missing.json")
    assert "could not read" in info.value.errors[0]
    (tmp_path / "list.json").write_text("[]")
    with pytest.raises(MeasurementFileError) as info:
        load_measurement_file(tmp_path / "list.json")
    assert info.value.errors == ["(top level): must be a JSON object (got list)"]


def test_magnitude_only_channel(good):
    data = copy.deepcopy(good)
    ch = data["channels"][0]
    ch["magnitude"] = list(np.hypot(ch.pop("re"), ch.pop("im")))
    m = parse_measurement(data)
    assert m.channels[0].magnitude_only and np.isrealobj(m.channels[0].data.real)
