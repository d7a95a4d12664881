"""The ride scenario format (models/ride/fields.py, full_vehicle_scenario.py,
quarter_car_scenario.py, scenario.py): pydantic models with every field described and
documented, unknown fields refused at every level, the import order fields -> models ->
dispatcher, and the published schema."""

import ast
import copy
import json
import re
import typing
from pathlib import Path

import pytest
from pydantic import BaseModel

from models.ride import full_vehicle_scenario as fvs
from models.ride import quarter_car_scenario as qcs
from models.ride.scenario import ScenarioError, expand_cases, json_schema, prepare

ROOT = Path(__file__).resolve().parents[1]
EX = ROOT / "examples"
RIDE = ROOT / "models" / "ride"
ROOTS = {"full_vehicle": fvs.FullVehicleScenario, "quarter_car": qcs.QuarterCarScenario}


def _models(annotation) -> list[type[BaseModel]]:
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return [annotation]
    return [m for arg in typing.get_args(annotation) for m in _models(arg)]


def _fields(root: type[BaseModel]) -> list[tuple[str, str, object]]:
    """(model name, field name in the file, FieldInfo) of the root model and all it contains."""
    seen, todo, out = set(), [root], []
    while todo:
        model = todo.pop()
        if model in seen:
            continue
        seen.add(model)
        for name, info in model.model_fields.items():
            out.append((model.__name__, info.alias or name, info))
            todo.extend(_models(info.annotation))
    return out


@pytest.mark.parametrize("kind", sorted(ROOTS))
def test_every_field_has_a_description_with_its_meaning(kind):
    missing = [f"{m}.{n}" for m, n, info in _fields(ROOTS[kind]) if not (info.description or "").strip()]
    assert not missing, f"fields without Field(description=...): {missing}"


@pytest.mark.parametrize("kind", sorted(ROOTS))
def test_every_field_is_named_in_the_ride_scenario_page(kind):
    text = (ROOT / "docs" / "ride-scenario.md").read_text(encoding="utf-8")  # read only
    code = "\n".join(re.findall(r"`([^`\n]+)`", text))
    missing = sorted(
        {f"{m}.{n}" for m, n, _ in _fields(ROOTS[kind]) if not re.search(rf"(?<![\w]){re.escape(n)}(?![\w])", code)}
    )
    assert not missing, f"fields named nowhere in docs/ride-scenario.md (as `code`): {missing}"


def _ride_imports(path: Path) -> set[str]:
    """The models/ride modules a file imports, at the top or inside functions."""
    out = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom):
            if node.level == 1:
                out |= {node.module} if node.module else {a.name for a in node.names}
            elif (node.module or "").startswith("models.ride"):
                rest = node.module.removeprefix("models.ride").lstrip(".")
                out |= {rest.split(".")[0]} if rest else {a.name for a in node.names}
    return out


def test_fields_then_models_then_dispatcher_no_cycle():
    imports = {p.stem: _ride_imports(p) for p in RIDE.glob("*.py")}
    assert not imports["fields"], imports["fields"]  # the shared definitions import no ride module
    assert [m for m, used in imports.items() if "scenario" in used] == []  # nothing imports the dispatcher
    for kind in ("full_vehicle_scenario", "quarter_car_scenario"):
        assert "fields" in imports[kind] and not imports[kind] & {"full_vehicle", "quarter_car", kind}
    assert {"fields", "full_vehicle_scenario", "quarter_car_scenario"} <= imports["scenario"]

    def cycle_from(start, path=()):
        for nxt in imports.get(start, ()):
            if nxt in path or nxt == start:
                return [*path, start, nxt]
            if found := cycle_from(nxt, (*path, start)):
                return found
        return None

    assert [c for m in imports if (c := cycle_from(m))] == []


def _full():
    return json.loads((EX / "ride-seed001-rem-vs-hem.json").read_text())


def _quarter():
    return json.loads((EX / "ride-seed000-quarter-car.json").read_text())


def test_validate_alone_refuses_unknown_fields_at_every_level():
    single = _full()
    del single["cases"]
    single["mounts"] = copy.deepcopy(single["mount_sets"]["HEM"])
    single["mounts"][1]["decoupler"]["mm"] = 1
    single["vehicle"]["axles"]["aa"] = 1
    with pytest.raises(ScenarioError) as e:
        fvs.validate(single)
    assert e.value.errors == ["vehicle.axles.aa: unknown field", "mounts[1].decoupler.mm: unknown field"]
    quarter = _quarter()
    quarter["mounts"][0] = {
        "name": "fitted",
        "fit": {
            "K": {"form": "power_law", "b1": 1e5, "b2": 0.1, "bb": 0},
            "C": {"form": "logarithmic", "s1": 10.0, "s2": 1e3},
        },
    }
    with pytest.raises(ScenarioError) as e:
        qcs.validate(quarter)
    assert e.value.errors == ["mounts[0].fit.K.bb: unknown field"]


def test_a_rubber_mount_refuses_the_hydraulic_fields():
    single = _full()
    del single["cases"]
    single["mounts"] = "REM"
    single["mount_sets"]["REM"][0]["k_r"] = 1.0
    with pytest.raises(ScenarioError) as e:
        expand_cases(single)
    assert e.value.errors == ["mounts[0].k_r: unknown field"]


def test_list_items_and_the_first_broken_rule_are_named():
    single = _full()
    del single["cases"]
    single["vehicle"]["tyre"]["k"][2] = 0  # the docs' example
    single["vehicle"]["suspension"]["c"] = [1.0, 2.0]
    single["vehicle"]["engine"]["cg"][1] = "left"
    single["engine_excitation"]["enabled"] = 1
    single["simulation"]["duration"] = -1e30  # the sign, not also the magnitude
    with pytest.raises(ScenarioError) as e:
        expand_cases(single)
    assert e.value.errors == [
        "vehicle.engine.cg[1]: must be a finite number",
        "vehicle.suspension.c: must have 4 entries (got 2)",
        "vehicle.tyre.k[2]: must be > 0 (got 0)",
        "engine_excitation.enabled: must be true or false",
        "simulation.duration: must be > 0 (got -1e+30)",
    ]


def test_shape_errors_come_alone_and_before_the_values():
    doc = _full()
    doc["simulation"]["duration"] = -1  # a value: checked per case, after the shape
    doc["mount_sets"]["HEM"][0]["inertia_track"]["mass"] = 30.8
    doc["cases"][1]["set"]["mounts.0.k_rr"] = 1.0
    with pytest.raises(ScenarioError) as e:
        prepare(doc)
    assert e.value.errors == [
        "mount_sets.HEM[0].inertia_track.mass: unknown field",
        "cases[1].set.mounts.0.k_rr: unknown field 'k_rr' in the path",
    ]


def test_defaults_are_the_models_declared_ones():
    assert fvs.DEFAULTS["simulation"] == {
        "duration": 20.0,
        "fs": 1000.0,
        "discard": 0.0,
        "warmup": 5.0,
        "hydraulic_mode": "auto",
        "switch_hz": 50.0,
    }
    assert fvs.DEFAULTS["road"] == {
        "method": "white_noise",
        "seed": 0,
        "coherence": 0.0,
        "dx": 0.02,
        "n_cut": 0.0011,
        "band": [0.011, 2.83],
    }
    assert fvs.DEFAULTS["outputs"] == {"psd": False, "psd_fmax_hz": 100.0, "time_histories": False, "decimate": 1}
    assert qcs.DEFAULTS == {
        "excitation": {"amplitudes_m": [1e-4, 2e-4, 2e-3], "omega_rad_s": {"start": 2.5, "stop": 250.0, "step": 2.5}},
        "simulation": {"settle_s": 3.0, "rtol": 1e-4, "method": "RK45", "points_per_period": 40},
    }
    # the checked scenario keeps its numbers as written: 1400, not 1400.0
    case = expand_cases(_full())[0]
    assert case["operating"] == {"rpm": 1400, "gear": 5} and isinstance(case["operating"]["rpm"], int)


def test_the_published_schema_describes_every_property_and_has_no_refs():
    schema = json_schema()
    text = json.dumps(schema)
    assert "$ref" not in text and "$defs" not in text
    full, quarter, example = schema["anyOf"]
    assert full["properties"]["model"]["const"] == "full_vehicle"
    assert quarter["properties"]["model"]["const"] == "quarter_car" and "model" in quarter["required"]

    def walk(node, path):
        if isinstance(node, dict):
            if node.get("type") == "object" and "properties" in node:
                assert node.get("additionalProperties") is False, path
                for name, prop in node["properties"].items():
                    assert prop.get("description"), f"{path}.{name}"
            for key, value in node.items():
                walk(value, f"{path}.{key}")
        elif isinstance(node, list):
            for i, value in enumerate(node):
                walk(value, f"{path}[{i}]")

    walk(full, "full")
    walk(quarter, "quarter")
    rpm = full["properties"]["operating"]["properties"]["rpm"]
    assert (rpm["exclusiveMinimum"], rpm["maximum"]) == (0, 20000.0)
    mounts = full["properties"]["mounts"]["anyOf"]
    assert mounts[0]["type"] == "array" and mounts[1]["type"] == "string"
