"""The fields a ride scenario may have: anything else is refused as an unknown field.

:func:`unknown_fields` walks a scenario (either model) against the tree of known keys below
and gives one ``"path: unknown field"`` line for every key the validators would otherwise
ignore, at the top level, nested, inside ``mount_sets`` and in the dotted paths (and values)
of a case's ``set``. A misspelt ``"durration"`` would have run the default duration without
a word. A section that must be an object and is something else (``"simulation": []``) is
refused here too: the validators merged it with their defaults and failed with a TypeError.
"""

from __future__ import annotations

from typing import Any

ANY = None  #: a value of any shape (a fitted curve's parameters)

_RUBBER_OR_HYDRAULIC: dict[str, Any] = {
    "name": {},
    "position": {},
    "kind": {},
    "k": {},
    "c": {},
    "c_added": {},
    "k_r": {},
    "c_r": {},
    "k_h1": {},
    "k_h2": {},
    "inertia_track": {"m": {}, "c": {}},
    "decoupler": {"m": {}, "c": {}},
}
_MOUNTS = [_RUBBER_OR_HYDRAULIC]  # a list: its items have these fields

FULL_VEHICLE: dict[str, Any] = {
    "format": {},
    "model": {},
    "name": {},
    "notes": ANY,
    "vehicle": {
        "body": {"mass": {}, "pitch_inertia": {}, "roll_inertia": {}},
        "engine": {"mass": {}, "pitch_inertia": {}, "roll_inertia": {}, "cg": {}},
        "axles": {"a": {}, "b": {}, "front_half_track": {}, "rear_half_track": {}},
        "unsprung_mass": {},
        "suspension": {"k": {}, "c": {}},
        "tyre": {"k": {}, "c": {}},
    },
    "mounts": _MOUNTS,
    "mount_sets": {"*": _MOUNTS},
    "engine_excitation": {
        "enabled": {},
        "reciprocating_mass": {},
        "crank_radius": {},
        "rod_ratio": {},
        "pitch_arm": {},
        "roll_fluctuation": {},
        "torque_coefficients": {},
        "order": {},
    },
    "drivetrain": {"wheel_radius": {}, "final_drive": {}, "gears": {}},
    "operating": {"rpm": {}, "gear": {}, "speed_kmh": {}},
    "road": {"class": {}, "gd0": {}, "method": {}, "seed": {}, "coherence": {}, "dx": {}, "n_cut": {}, "band": {}},
    "simulation": {"duration": {}, "fs": {}, "warmup": {}, "discard": {}, "hydraulic_mode": {}, "switch_hz": {}},
    "outputs": {"psd": {}, "psd_fmax_hz": {}, "time_histories": {}, "decimate": {}},
    "cases": [{"name": {}, "set": "set"}],
}

QUARTER_CAR: dict[str, Any] = {
    "format": {},
    "model": {},
    "name": {},
    "notes": ANY,
    "vehicle": {k: {} for k in ("m_s", "m_u", "b_sl", "b_snl", "b_sy", "k_sl", "k_snl", "k_t")},
    "mounts": [{"name": {}, "seed000": {}, "fit": ANY, "k": {}, "c": {}}],
    "excitation": {"amplitudes_m": {}, "omega_rad_s": {"start": {}, "stop": {}, "step": {}}},
    "simulation": {"settle_s": {}, "rtol": {}, "method": {}, "points_per_period": {}},
}


def _path(parts: list[str | int]) -> str:
    out = ""
    for part in parts:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out


def _walk(value: Any, known: Any, parts: list[str | int], root: dict[str, Any], found: list[str]) -> None:
    if known is ANY or known == {}:
        return
    if isinstance(known, list):
        if isinstance(value, list):
            for i, item in enumerate(value):
                _walk(item, known[0], parts + [i], root, found)
        return
    if known == "set":
        if isinstance(value, dict):
            for dotted, item in value.items():
                _set_entry(dotted, item, parts, root, found)
        return
    if not isinstance(value, dict):
        if value is not None and parts:  # null: the default; the top level: the validators say it
            found.append(f"{_path(parts)}: must be an object (got {type(value).__name__})")
        return
    for key, item in value.items():
        sub = known.get(key, known.get("*", KeyError)) if isinstance(key, str) else KeyError
        if sub is KeyError:
            found.append(f"{_path(parts + [key])}: unknown field")
        else:
            _walk(item, sub, parts + [key], root, found)


def _set_entry(dotted: Any, value: Any, parts: list[str | int], root: dict[str, Any], found: list[str]) -> None:
    """A case's ``"set": {"mounts.0.c_added": value}``: the path must lead to a known field."""
    where = _path(parts + [dotted]) if isinstance(dotted, str) else _path(parts)
    known: Any = root
    for key in str(dotted).split("."):
        if isinstance(known, list):
            if not key.isdigit():
                found.append(f"{where}: unknown field {key!r} in the path (a list item's number is expected)")
                return
            known = known[0]
            continue
        if known is ANY or known == {} or known == "set" or key in ("cases",):
            found.append(f"{where}: unknown field {key!r} in the path")
            return
        known = known.get(key, known.get("*", KeyError))
        if known is KeyError:
            found.append(f"{where}: unknown field {key!r} in the path")
            return
    _walk(value, known, parts + [dotted], root, found)


def unknown_fields(scenario: Any) -> list[str]:
    """``"path: unknown field"`` for every key of ``scenario`` that no validator reads."""
    if not isinstance(scenario, dict):
        return []
    root = QUARTER_CAR if scenario.get("model") == "quarter_car" else FULL_VEHICLE
    found: list[str] = []
    _walk(scenario, root, [], root, found)
    return found


def _schema(known: Any) -> dict[str, Any]:
    if known is ANY or known == {}:
        return {}
    if known == "set":
        return {"type": "object", "description": 'dotted paths into the scenario ("operating.rpm") and their values'}
    if isinstance(known, list):
        return {"type": "array", "items": _schema(known[0])}
    properties = {k: _schema(v) for k, v in known.items() if k != "*"}
    return {
        "type": "object",
        "properties": properties,
        "additionalProperties": _schema(known["*"]) if "*" in known else False,
    }


def json_schema() -> dict[str, Any]:
    """The published request schema of a ride: either model's fields, nothing else, or
    ``{"example": name}``."""
    full, quarter = _schema(FULL_VEHICLE), _schema(QUARTER_CAR)
    full["properties"]["model"] = {"enum": ["full_vehicle"]}
    quarter["properties"]["model"] = {"enum": ["quarter_car"]}
    quarter["required"] = ["model"]
    for s in (full, quarter):
        s["properties"]["format"] = {"enum": ["mountopt.ride/1"]}
        s["required"] = [*s.get("required", []), "format"]
    example = {
        "type": "object",
        "properties": {"example": {"type": "string", "pattern": r"^ride-[A-Za-z0-9._-]+\.json$"}},
        "required": ["example"],
        "additionalProperties": False,
    }
    return {
        "description": 'a mountopt.ride/1 scenario (full vehicle or quarter car), or {"example": "ride-....json"}',
        "anyOf": [full, quarter, example],
    }
