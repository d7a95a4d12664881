"""Error reports of the file formats: one ``"path: reason"`` line per problem, and the
JSON reader every loader uses."""

from __future__ import annotations

import json
from pathlib import Path
from collections.abc import Mapping
from typing import Any

from pydantic import ValidationError

from .effect_specs import EFFECT_TYPES
from .mount_specs import MOUNT_KINDS
from .spec_fields import MAX_FILE_BYTES, show

#: The mountopt document formats.
DOCUMENT_FORMATS = ("mountopt.system/1", "mountopt.study/1", "mountopt.measurement/1", "mountopt.ride/1")


def error_path(loc: tuple) -> str:
    """``('mounts', 1, 'k0', 2)`` -> ``mounts[1].k0[2]``; the union tag is dropped."""
    out = ""
    for i, part in enumerate(loc):
        if isinstance(part, int):
            out += f"[{part}]"
            continue
        # pydantic puts the discriminator tag after the list index; it is not in the file.
        if (
            i >= 2
            and isinstance(loc[i - 1], int)
            and ((loc[i - 2] == "mounts" and part in MOUNT_KINDS) or (loc[i - 2] == "effects" and part in EFFECT_TYPES))
        ):
            continue
        text = str(part)
        if not text.isprintable() or len(text) > 80:
            text = show(text, 80)
        out += f".{text}" if out else text
    return out or "(top level)"


def error_reason(err: Mapping[str, Any]) -> str:
    """The reason of one pydantic error (an item of ``ValidationError.errors()``), worded as
    the system file's messages: ``must be > 0 (got -5.0)``, ``field required``."""
    kind, ctx, value = err["type"], err.get("ctx") or {}, err.get("input")
    if kind == "missing":
        return "field required"
    if kind == "extra_forbidden":
        return "unknown field"
    if kind in ("greater_than", "greater_than_equal", "less_than", "less_than_equal"):
        op, key = {
            "greater_than": (">", "gt"),
            "greater_than_equal": (">=", "ge"),
            "less_than": ("<", "lt"),
            "less_than_equal": ("<=", "le"),
        }[kind]
        return f"must be {op} {ctx[key]} (got {show(value)})"
    if kind == "literal_error":
        return f"must be {ctx.get('expected')} (got {show(value)})"
    if kind in ("model_type", "model_attributes_type", "dict_type"):
        return f"must be an object (got {show(value)})"
    if kind in ("too_long", "too_short"):
        bound = ctx["max_length"] if kind == "too_long" else ctx["min_length"]
        return (
            f"must have at {'most' if kind == 'too_long' else 'least'} {bound} "
            f"{'entry' if bound == 1 else 'entries'} (got {ctx['actual_length']})"
        )
    if kind in ("string_too_long", "string_too_short"):
        bound = ctx["max_length"] if kind == "string_too_long" else ctx["min_length"]
        length = len(value) if isinstance(value, str) else "?"
        return (
            f"must have at {'most' if kind == 'string_too_long' else 'least'} {bound} "
            f"character{'' if bound == 1 else 's'} (got {length})"
        )
    if kind == "string_type":
        return f"must be a string (got {show(value)})"
    if kind == "union_tag_not_found":
        if ctx.get("discriminator") == "'type'":
            return f"field required (one of {', '.join(EFFECT_TYPES)})"
        return "field required (one of 'rubber', 'fitted', 'rod')"
    if kind == "union_tag_invalid":
        if ctx.get("discriminator") == "'type'":
            return f"unknown effect type {show(ctx.get('tag'))} (one of {', '.join(EFFECT_TYPES)})"
        return f"must be 'rubber', 'fitted' or 'rod' (got {show(ctx.get('tag'))})"
    msg = err["msg"].removeprefix("Value error, ").replace("Input should be", "must be")
    return msg[:1].lower() + msg[1:]


def format_validation_errors(exc: ValidationError) -> list[str]:
    """One ``"path: reason"`` line for every error in a pydantic ValidationError."""
    lines = []
    for err in exc.errors(include_url=False):
        loc = tuple(err["loc"])
        if err["type"] in ("union_tag_not_found", "union_tag_invalid"):
            # the problem is the tag field, not the whole mount or effect
            loc += ("type",) if (err.get("ctx") or {}).get("discriminator") == "'type'" else ("kind",)
        lines.append(f"{error_path(loc)}: {error_reason(err)}")
    return lines


def other_format_error(data: object, expected: str) -> str | None:
    """One line when ``data`` is another mountopt format than ``expected`` (instead of a
    wall of "field required" lines), else None. The service names the commands that read it
    (app/formats.py)."""
    fmt = data.get("format") if isinstance(data, dict) else None
    if fmt != expected and isinstance(fmt, str) and fmt in DOCUMENT_FORMATS:
        return f"format: this is a {fmt} document, not a {expected} one"
    return None


def read_json_file(path: str | Path, max_bytes: int = MAX_FILE_BYTES) -> Any:
    """The decoded JSON document in ``path`` (UTF-8, a BOM allowed, at most ``max_bytes``);
    ValueError with a one-line reason naming the file or the line otherwise."""
    try:
        with open(path, "rb") as fh:
            raw = fh.read(max_bytes + 1)
    except OSError as exc:
        raise ValueError(f"{path}: could not read ({exc.strerror or exc})") from None
    if len(raw) > max_bytes:
        raise ValueError(f"{path}: could not read (larger than {max_bytes} bytes)")
    try:
        return json.loads(raw.decode("utf-8-sig"))
    except UnicodeDecodeError as exc:
        raise ValueError(f"{path}: could not read (not UTF-8: {exc.reason})") from None
    except json.JSONDecodeError as exc:
        raise ValueError(f"line {exc.lineno} column {exc.colno}: invalid JSON: {exc.msg}") from None
    except ValueError as exc:  # e.g. an integer with too many digits
        raise ValueError(f"{path}: invalid JSON: {exc}") from None
    except RecursionError:
        raise ValueError(f"{path}: invalid JSON: nested too deeply") from None


def error_in_file(error: str, prefix: str, file_name: str) -> str:
    """An error of a system file that another document names: ``"format: must be ..."`` ->
    ``"system.format: must be ... (in FILE)"``, so the field path stays first."""
    path, sep, reason = error.partition(": ")
    if not sep or path.startswith("(") or " " in path:
        return f"{prefix}: {error} (in {file_name})"
    return f"{prefix}.{path}: {reason} (in {file_name})"
