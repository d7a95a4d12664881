"""The measured-data file, ``"format": "mountopt.measurement/1"`` (docs/measurement-file.md).

A measurement holds the tested ``system`` (inline, or a file name resolved beside the
measurement file, then in ``examples/``), a ``sweep`` (``order`` 2 and ``rpm[]``) and
``channels[]``. Each channel is an ``acceleration`` (``body``, ``point``, ``direction``
x|y|z, m/s²) or a ``mount_force`` (``mount``, local ``axis`` u|v|w|axial, N), with the order
phasors ``re[]``/``im[]`` (phase reference: the model's excitation, force phase 0) or
``magnitude[]`` only, and ``noise_std``: the standard deviation of each of the real and
imaginary parts (a number, or one per rpm). ``point`` is a system point name or a mount
name (the mount's elastic centre on that body).

:func:`parse_measurement` returns a :class:`Measurement` or raises
:class:`MeasurementFileError` with one ``"path: reason"`` line per problem.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import BaseModel, BeforeValidator, ConfigDict, Field, ValidationError

from models.channels import ChannelSpec
from models.checks import physical_errors
from models.mount_specs import RodMount
from models.spec_errors import format_validation_errors, other_format_error, read_json_file
from models.spec_fields import MAX_POINTS, Coordinate, Num, case, finite_number, schema_rules
from models.system import Point, SystemFileError, SystemReference, SystemSpec, parse_system
from models.text import JsonSchema, blank_pattern

from ..system_reference import EXAMPLES_DIR, resolve_system_name

FORMAT = "mountopt.measurement/1"
MAX_CHANNELS = 512
MAX_RPM = 2000
MAX_FILE_BYTES = 32 * 1024 * 1024
MAX_NAME = 200
MAX_ERRORS = 100
# Physical ranges of order phasors in m/s² or N and of their noise: beyond them the
# normalised residuals (value / σ) overflow the fit's χ² instead of meaning anything.
MAX_VALUE = 1e9
MIN_NOISE_STD = 1e-12


class MeasurementFileError(ValueError):
    """A measurement file that is malformed or inconsistent; ``errors``: "path: reason"."""

    def __init__(self, errors: list[str]):
        self.errors = list(errors)[: MAX_ERRORS + 1]
        super().__init__("invalid measurement file:\n" + "\n".join("  " + e for e in self.errors))


def _show(v: object, limit: int = 50) -> str:
    t = repr(v)
    return t if len(t) <= limit else t[: limit - 3] + "..."


def _number_list(v: object) -> object:
    if not isinstance(v, (list, tuple)):
        raise ValueError(f"must be a list of numbers (got {_show(v)})")
    if len(v) > MAX_RPM:
        raise ValueError(f"too many values: {len(v)} (at most {MAX_RPM})")
    return v


def _noise(v: object) -> object:
    if isinstance(v, (list, tuple)):
        return _number_list(v)
    return finite_number(v)


def _name(v: object) -> str:
    if not isinstance(v, str):
        raise ValueError(f"must be a string (got {_show(v)})")
    if not v.strip():
        raise ValueError("must not be empty")
    if len(v) > MAX_NAME:
        raise ValueError(f"too long: {len(v)} characters (at most {MAX_NAME})")
    if any(not c.isprintable() for c in v):
        raise ValueError("must not contain control characters")
    return v


def _point(v: object) -> object:
    if isinstance(v, (list, tuple)):
        if len(v) != 3:
            raise ValueError(f"must be a point name or coordinates [x, y, z] in m (got {len(v)} numbers)")
        return tuple(finite_number(x) for x in v)
    return _name(v)


# The rules of the validators above and of parse_measurement that JSON Schema can carry, for
# the published schema (app/main._openapi); a check across values (one value per rpm, the
# modulus of re and im, names of the system) stays with parse_measurement.

#: str.isprintable() of _name as a JSON Schema pattern: no character of Unicode category C
#: (control, format, surrogate, private use, unassigned) or Z (separators) but the space.
PRINTABLE_PATTERN = "^(?:[^\\p{C}\\p{Z}]| )*$"
#: _name's rule: not blank, at most MAX_NAME characters, printable.
NAME_SCHEMA = JsonSchema(
    minLength=1, maxLength=MAX_NAME, pattern=PRINTABLE_PATTERN, **{"not": {"pattern": blank_pattern()}}
)


def _numbers(*, minimum: float, maximum: float, **keywords: object) -> JsonSchema:
    """_number_list's length and _plausible's range of each value (m/s² or N)."""
    return JsonSchema(
        type="array", maxItems=MAX_RPM, items={"type": "number", "minimum": minimum, "maximum": maximum}, **keywords
    )


Name = Annotated[str, BeforeValidator(_name), NAME_SCHEMA]
#: A channel's location: a point or mount name, or coordinates [x, y, z] (m, global axes,
#: within a system point's ±MAX_COORDINATE_M).
PointRef = Annotated[Annotated[str, NAME_SCHEMA] | tuple[Coordinate, Coordinate, Coordinate], BeforeValidator(_point)]
#: re[] or im[]: each part within ±MAX_VALUE (the modulus of the two is _plausible's).
Parts = Annotated[list[Num], BeforeValidator(_number_list), _numbers(minimum=-MAX_VALUE, maximum=MAX_VALUE)]
#: magnitude[]: >= 0, at most MAX_VALUE, and not all 0 (_plausible).
Magnitudes = Annotated[
    list[Num],
    BeforeValidator(_number_list),
    _numbers(minimum=0, maximum=MAX_VALUE, contains={"exclusiveMinimum": 0}),
]
NOISE_STD = {"type": "number", "minimum": MIN_NOISE_STD, "maximum": MAX_VALUE}


class _NoiseSchema:
    """Publishes noise_std as _noise and _plausible accept it: a number in
    [MIN_NOISE_STD, MAX_VALUE], or a list of them."""

    def __get_pydantic_json_schema__(self, core_schema: Any, handler: Any) -> dict[str, Any]:
        return {"anyOf": [NOISE_STD, {"type": "array", "maxItems": MAX_RPM, "items": NOISE_STD}]}


def _quantity_fields(schema: dict[str, Any]) -> dict[str, Any]:
    """parse_measurement's fields per quantity: body, point and direction for an acceleration,
    mount and axis for a mount force, and not the other quantity's."""
    sensor, force = ["body", "point", "direction"], ["mount", "axis"]
    return {
        "oneOf": [
            case(schema, given=sensor, absent=force, where={"quantity": {"const": "acceleration"}}),
            case(schema, given=force, absent=sensor, where={"quantity": {"const": "mount_force"}}),
        ]
    }


def _phasors(schema: dict[str, Any]) -> dict[str, Any]:
    """parse_measurement's data: re[] and im[] together, or magnitude[] alone; and not every
    re and im 0 (_plausible)."""
    zeros = {"type": "array", "items": {"const": 0}}
    return {
        "oneOf": [
            case(schema, given=["re", "im"], absent=["magnitude"]),
            case(schema, given=["magnitude"], absent=["re", "im"]),
        ],
        "not": {"required": ["re", "im"], "properties": {"re": zeros, "im": zeros}},
    }


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid")


class Sweep(_Model):
    """``order`` (2: the modelled order) and the engine speeds ``rpm[]`` (rev/min, > 0)."""

    order: Literal[2] = Field(description="The engine order of the phasors: 2.")
    rpm: Annotated[
        list[Annotated[Num, Field(gt=0, le=20000)]],
        BeforeValidator(_number_list),
        Field(min_length=2),
        JsonSchema(maxItems=MAX_RPM),
    ] = Field(description="Engine speeds, rev/min (> 0, strictly increasing, 2-2000 values).")


class ChannelData(_Model):
    """One measured channel (see the module doc). Units m/s² or N."""

    model_config = ConfigDict(json_schema_extra=schema_rules(_quantity_fields, _phasors))

    name: Name = Field(description="The channel's name, unique in the file.")
    quantity: Literal["acceleration", "mount_force"] = Field(description="acceleration (m/s²) or mount_force (N).")
    body: Literal["powertrain", "chassis"] | None = Field(
        None, description="acceleration: the body the sensor sits on, powertrain or chassis."
    )
    point: PointRef | None = Field(
        None,
        description="acceleration: a system point, a mount name (its elastic centre on that body), or coordinates [x, y, z] in m.",
    )
    direction: Literal["x", "y", "z"] | None = Field(None, description="acceleration: the global axis, x, y or z.")
    mount: Name | None = Field(None, description="mount_force: the mount.")
    axis: Literal["u", "v", "w", "axial"] | None = Field(
        None, description="mount_force: the local axis, u, v, w (rubber) or axial (rod)."
    )
    re: Parts | None = Field(None, description="Real parts of the order phasors, one per rpm (with im).")
    im: Parts | None = Field(None, description="Imaginary parts of the order phasors, one per rpm (with re).")
    magnitude: Magnitudes | None = Field(
        None, description="Magnitudes only, one per rpm (>= 0), when the phase was not measured."
    )
    noise_std: Annotated[float | list[Num], BeforeValidator(_noise), _NoiseSchema()] = Field(
        description="Standard deviation of each of the real and imaginary parts (> 0): a number, or one per rpm."
    )
    unit: str | None = Field(None, description="Informative unit, not checked.")


def _channels(v: object) -> object:
    if not isinstance(v, (list, tuple)):
        raise ValueError(f"must be a list (got {_show(v)})")
    if len(v) > MAX_CHANNELS:
        raise ValueError(f"too many channels: {len(v)} (at most {MAX_CHANNELS})")
    if not v:
        raise ValueError("at least one channel is required")
    return v


class MeasurementFile(_Model):
    """The whole file (structure only; cross-references are checked by parse_measurement)."""

    format: Literal["mountopt.measurement/1"] = Field(description="The format and its version: mountopt.measurement/1.")
    name: Name | None = Field(None, description="The measurement's name (default: the system's).")
    notes: str | None = Field(None, description="Free text.")
    system: SystemReference = Field(
        description="The tested system: a mountopt.system/1 object, or a file name (beside the file, then examples/)."
    )
    sweep: Sweep = Field(description="The engine-speed sweep.")
    phase_reference: Literal["excitation", "unknown"] = Field(
        "excitation",
        description="excitation (phases against the model's excitation, force phase 0) or unknown (one common phase is fitted).",
    )
    channels: Annotated[
        list[ChannelData], BeforeValidator(_channels), JsonSchema(minItems=1, maxItems=MAX_CHANNELS)
    ] = Field(description="The measured channels (1-512).")


@dataclass
class Channel:
    """A parsed channel: ``spec`` for models.channels, the data and the noise.

    data: (W,) complex (NaN imaginary part unused when ``magnitude_only``); noise: (W,) > 0.
    """

    name: str
    spec: ChannelSpec
    data: np.ndarray
    noise: np.ndarray
    magnitude_only: bool
    group: str  # "powertrain", "chassis" or "mount"
    mount: str | None  # the mount the channel belongs to (a mount point or a mount force)


@dataclass
class Measurement:
    """A validated measurement: the tested system, the sweep and the channels."""

    name: str
    system: SystemSpec
    system_source: str  # "inline" or the resolved file name
    rpm: np.ndarray
    channels: list[Channel] = field(default_factory=list)
    raw: dict = field(default_factory=dict)
    phase_unknown: bool = False  # phases referred to a tachometer with an unknown constant offset

    @property
    def frequency_hz(self) -> np.ndarray:
        return 2.0 * self.rpm / 60.0


def _plausible(at: str, ch, values: np.ndarray, sigma: np.ndarray, errors: list[str]) -> bool:  # noqa: ANN001
    """Append an error (and return False) for values or noise outside the physical ranges."""
    field = (
        "magnitude"
        if ch.magnitude is not None
        else ("re" if np.abs(values.real).max() >= np.abs(values.imag).max() else "im")
    )
    peak = float(np.abs(values).max())
    if peak > MAX_VALUE:
        errors.append(
            f"{at}.{field}: values up to {peak:.3g} are not a measured phasor (at most {MAX_VALUE:g} m/s² or N)"
        )
    elif peak == 0:  # a noisy sensor never reads exactly 0 everywhere
        errors.append(
            f"{at}.{field}: every value is 0, which no sensor with noise measures (a dead or "
            "unconnected channel?): leave the channel out"
        )
    elif sigma.min() < MIN_NOISE_STD or sigma.max() > MAX_VALUE:
        bad = sigma.min() if sigma.min() < MIN_NOISE_STD else sigma.max()
        errors.append(
            f"{at}.noise_std: {bad:.3g} is outside the physical range [{MIN_NOISE_STD:g}, {MAX_VALUE:g}] (m/s² or N)"
        )
    else:
        return True
    return False


def parse_measurement(
    data: object,
    *,
    base_dir: str | Path | None = None,
    allow_paths: bool = True,
    examples_dir: str | Path | None = None,
) -> Measurement:
    """Validate a decoded measurement file.

    ``base_dir``: where a system given by file name is looked for first (then examples/).
    ``allow_paths=False`` (the API) accepts only plain file names from examples/.
    ``examples_dir``: that examples folder (default: the repository's ``examples/``).
    """
    if not isinstance(data, dict):
        raise MeasurementFileError([f"(top level): must be a JSON object (got {type(data).__name__})"])
    if (wrong := other_format_error(data, "mountopt.measurement/1")) is not None:
        raise MeasurementFileError([wrong])
    try:
        mf = MeasurementFile.model_validate(data)
    except ValidationError as exc:
        lines = format_validation_errors(exc)
        raise MeasurementFileError(lines[:MAX_ERRORS]) from None
    # the system
    if isinstance(mf.system, str):
        try:
            spec, path = resolve_system_name(
                mf.system,
                base_dir=None if base_dir is None else Path(base_dir),
                allow_paths=allow_paths,
                examples_dir=Path(examples_dir or EXAMPLES_DIR),
            )
        except SystemFileError as exc:
            raise MeasurementFileError(exc.errors) from None
        source = str(path)
    else:
        try:
            spec = parse_system(mf.system)
        except SystemFileError as exc:
            raise MeasurementFileError(
                [f"system.{e}" if not e.startswith("(") else f"system: {e}" for e in exc.errors]
            ) from None
        source = "inline"
    phys = physical_errors(spec)
    if phys:
        raise MeasurementFileError([f"system.{e}" for e in phys])
    rpm = np.asarray(mf.sweep.rpm, dtype=float)
    spec, located, errors = _sensor_points(spec, mf.channels)
    if np.any(np.diff(rpm) <= 0):
        errors.append("sweep.rpm: must be strictly increasing")
    n_w = len(rpm)
    mounts = {m.name: m for m in spec.mounts}
    points = {p.name: p for p in spec.points}
    channels: list[Channel] = []
    seen: dict[str, int] = {}
    for i, ch in enumerate(mf.channels):
        at = f"channels[{i}]"
        bad = len(errors)
        if ch.name in seen:
            errors.append(f"{at}.name: duplicate name {_show(ch.name)} (also channels[{seen[ch.name]}])")
        seen.setdefault(ch.name, i)
        group, owner = "mount", None
        if ch.quantity == "acceleration":
            for f in ("body", "point", "direction"):
                if getattr(ch, f) is None:
                    errors.append(f"{at}.{f}: field required for an acceleration channel")
            for f in ("mount", "axis"):
                if getattr(ch, f) is not None:
                    errors.append(f"{at}.{f}: not allowed for an acceleration channel")
            point = located.get(i, ch.point)  # a tuple still: refused in _sensor_points
            if isinstance(point, str) and ch.body is not None:
                if point in points:
                    if points[point].body != ch.body:
                        errors.append(f"{at}.point: point {point!r} is on the {points[point].body}, not the {ch.body}")
                elif point in mounts:
                    owner = point
                else:
                    errors.append(
                        f"{at}.point: no point or mount {_show(point)} "
                        f"(points: {', '.join(points) or 'none'}; mounts: {', '.join(mounts)})"
                    )
            group = ch.body or "chassis"
            location = point if isinstance(point, str) else None
            spec_c = ChannelSpec("acceleration", body=ch.body, location=location, direction=ch.direction)
        else:
            for f in ("mount", "axis"):
                if getattr(ch, f) is None:
                    errors.append(f"{at}.{f}: field required for a mount_force channel")
            for f in ("body", "point", "direction"):
                if getattr(ch, f) is not None:
                    errors.append(f"{at}.{f}: not allowed for a mount_force channel")
            if ch.mount is not None:
                if ch.mount not in mounts:
                    errors.append(f"{at}.mount: no mount {_show(ch.mount)} (mounts: {', '.join(mounts)})")
                elif ch.axis is not None:
                    rod = isinstance(mounts[ch.mount], RodMount)
                    if rod and ch.axis != "axial":
                        errors.append(f"{at}.axis: mount {ch.mount} is a rod: only 'axial' (got {ch.axis!r})")
                    if not rod and ch.axis == "axial":
                        errors.append(f"{at}.axis: mount {ch.mount} is a rubber mount: use u, v or w (got 'axial')")
            owner = ch.mount
            spec_c = ChannelSpec("mount_force", mount=ch.mount, axis=ch.axis)
        has_c = ch.re is not None or ch.im is not None
        if has_c and ch.magnitude is not None:
            errors.append(f"{at}.magnitude: give either re[] and im[] or magnitude[], not both")
        elif has_c and (ch.re is None or ch.im is None):
            missing = "im" if ch.im is None else "re"
            errors.append(f"{at}.{missing}: field required (re[] and im[] go together)")
        elif not has_c and ch.magnitude is None:
            errors.append(f"{at}.re: field required (give re[] and im[], or magnitude[])")
        for f in ("re", "im", "magnitude"):
            v = getattr(ch, f)
            if v is not None and len(v) != n_w:
                errors.append(f"{at}.{f}: must have one value per rpm ({n_w}, got {len(v)})")
        if ch.magnitude is not None and any(x < 0 for x in ch.magnitude):
            errors.append(f"{at}.magnitude: must be >= 0")
        noise = ch.noise_std
        if isinstance(noise, list):
            if len(noise) != n_w:
                errors.append(f"{at}.noise_std: must be a number or one value per rpm ({n_w}, got {len(noise)})")
            elif any(x <= 0 for x in noise):
                errors.append(f"{at}.noise_std: must be > 0")
        elif noise <= 0:
            errors.append(f"{at}.noise_std: must be > 0 (got {noise})")
        if len(errors) > bad:
            continue
        if ch.magnitude is not None:
            values = np.asarray(ch.magnitude, dtype=float) + 0j
        else:
            values = np.asarray(ch.re, dtype=float) + 1j * np.asarray(ch.im, dtype=float)
        sigma = np.broadcast_to(np.asarray(noise, dtype=float), (n_w,)).copy()
        if not _plausible(at, ch, values, sigma, errors):
            continue
        if ch.quantity == "mount_force":
            group = "mount"
        channels.append(Channel(ch.name, spec_c, values, sigma, ch.magnitude is not None, group, owner))
    if errors:
        raise MeasurementFileError(
            errors[:MAX_ERRORS]
            + ([f"(top level): {len(errors) - MAX_ERRORS} more errors not shown"] if len(errors) > MAX_ERRORS else [])
        )
    return Measurement(
        mf.name or spec.name, spec, source, rpm, channels, raw=data, phase_unknown=mf.phase_reference == "unknown"
    )


SENSOR_PREFIX = "sensor"


def _sensor_points(spec: SystemSpec, channels: list[ChannelData]) -> tuple[SystemSpec, dict[int, str], list[str]]:
    """Points for the channels located by coordinates.

    Each distinct (body, coordinates) becomes a system point ``sensor1``, ``sensor2``, …
    (a point of the system at the same place on the same body is used as it is), so the model,
    a body mode's participations and the reports treat it as any named point. Returns the
    system with those points, the point name per channel index, and the errors.
    """
    located: dict[int, str] = {}
    errors: list[str] = []
    where = {(p.body, tuple(float(x) for x in p.position)): p.name for p in spec.points}
    names = {p.name for p in spec.points} | {m.name for m in spec.mounts}
    added: list[Point] = []
    for i, ch in enumerate(channels):
        if not isinstance(ch.point, tuple) or ch.body is None:
            continue
        key = (ch.body, tuple(float(x) for x in ch.point))
        if key not in where:
            if len(spec.points) + len(added) >= MAX_POINTS:
                errors.append(
                    f"channels[{i}].point: too many locations (at most {MAX_POINTS} points with the system's)"
                )
                continue
            n = len(added) + 1
            while f"{SENSOR_PREFIX}{n}" in names:
                n += 1
            name = f"{SENSOR_PREFIX}{n}"
            names.add(name)
            added.append(Point(name=name, body=ch.body, position=key[1]))
            where[key] = name
        located[i] = where[key]
    if added:
        spec = spec.model_copy(update={"points": list(spec.points) + added})
    return spec, located, errors


def load_measurement_file(path: str | Path) -> Measurement:
    """Read and parse a measurement file; MeasurementFileError on any failure."""
    path = Path(path)
    try:
        data = read_json_file(path, MAX_FILE_BYTES)
    except ValueError as exc:
        raise MeasurementFileError([str(exc)]) from None
    return parse_measurement(data, base_dir=path.parent)
