"""The one rule for text that the service stores or shows: names, notes, labels, channel names.

- Every string (and every object key) of a document is made of Unicode scalar values: no
  lone UTF-16 surrogate (JSON's ``"\\ud800"`` decodes to one; it cannot be written as UTF-8,
  so every later read of it would fail), and no NUL (PostgreSQL cannot store it in text or
  JSON, and C strings end there).
- A name (of a study, a system, a mount, a token, a run) also has no control or other
  non-printing characters (Unicode category ``C*``: control, format, surrogate, private use,
  unassigned): a newline or a tab would break the one-line-per-error reports, the
  tab-separated listings and the logs.

:func:`text_problem` and :func:`name_problem` give the reason for one string;
:func:`document_text_errors` walks a decoded JSON document and gives one ``"path: reason"``
line per bad string; :data:`Text` and :data:`Name` are the pydantic field types.
:func:`printable` turns text that broke the rule before it existed into text that can be
sent (each lone surrogate becomes U+FFFD). :data:`TEXT_PATTERN` and :func:`name_pattern` are
the rule as JSON Schema patterns, for the published request schemas (:class:`JsonSchema`
adds keywords to a type's schema).
"""

from __future__ import annotations

import re
import unicodedata
from typing import Annotated, Any

from pydantic import AfterValidator, ValidationInfo

_BAD_SCALAR = re.compile("[\x00\ud800-\udfff]")
_LONE_SURROGATE = re.compile("[\ud800-\udfff]")
MAX_REPORTED = 20


def text_problem(value: str) -> str | None:
    """Why ``value`` may not be stored as text, or None."""
    bad = _BAD_SCALAR.search(value)
    if bad is None:
        return None
    c = bad.group()
    where = f"at character {bad.start()}"
    if c == "\x00":
        return f"must not contain NUL (U+0000, {where})"
    return f"must be valid Unicode text: a lone surrogate U+{ord(c):04X} {where} is not a character"


def name_problem(value: str) -> str | None:
    """Why ``value`` may not be a name, or None (the text rule, and no control characters)."""
    bad = _LONE_SURROGATE.search(value)
    if bad is not None:
        return text_problem(value)
    for i, c in enumerate(value):
        if unicodedata.category(c).startswith("C"):
            return f"must not contain control characters (U+{ord(c):04X} at character {i})"
    return None


#: JSON Schema ``pattern`` of text (:data:`Text`): no NUL. A lone surrogate cannot reach a
#: schema validator that reads UTF-8, so the pattern leaves it to the service.
TEXT_PATTERN = "^[^\\u0000]*$"
#: The whitespace that str.strip() removes from a name (the rest of it is of category C).
_BLANK = "".join(
    f"\\u{ord(c):04x}" for c in map(chr, range(0x3001)) if c.isspace() and not unicodedata.category(c).startswith("C")
)


def name_pattern(*, also: str = "") -> str:
    """The JSON Schema ``pattern`` of a name (:data:`Name`): no character of Unicode category
    C (``\\p{C}``: control, format, surrogate, private use, unassigned), and none of ``also``.
    A validator of a later Unicode version than this Python's (unicodedata.unidata_version)
    takes a character assigned since as a letter; name_problem refuses it as unassigned."""
    escaped = "".join(f"\\u{ord(c):04x}" for c in also)
    return f"^[^\\p{{C}}{escaped}]*$"


def blank_pattern() -> str:
    """The JSON Schema ``pattern`` of a blank name, all whitespace; ``{"not": {"pattern": ...}}``
    refuses it."""
    return f"^[{_BLANK}]*$"


class JsonSchema:
    """Annotation metadata that adds ``keywords`` to the JSON schema of the annotated type,
    for a rule a validator function checks (pydantic cannot see into the function)."""

    def __init__(self, **keywords: Any):
        self.keywords = keywords

    def __get_pydantic_json_schema__(self, core_schema: Any, handler: Any) -> dict[str, Any]:
        schema = dict(handler(core_schema))
        schema.update(self.keywords)
        return schema


def _path(parts: list[str | int]) -> str:
    out = ""
    for part in parts:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out or "(top level)"


def document_text_errors(data: Any, prefix: list[str | int] | None = None) -> list[str]:
    """``"path: reason"`` for every string and key of a decoded JSON document that breaks the
    text rule (at most MAX_REPORTED of them)."""
    found: list[str] = []
    # depth first, in document order; a str item of the stack is a finished report of a key
    stack: list[tuple[Any, list[str | int]] | str] = [(data, list(prefix or []))]
    while stack and len(found) < MAX_REPORTED:
        entry = stack.pop()
        if isinstance(entry, str):
            found.append(entry)
            continue
        value, parts = entry
        if isinstance(value, str):
            if (problem := text_problem(value)) is not None:
                found.append(f"{_path(parts)}: {problem}")
        elif isinstance(value, dict):
            for key, item in reversed(list(value.items())):
                if isinstance(key, str) and (problem := text_problem(key)) is not None:
                    shown = _LONE_SURROGATE.sub("\ufffd", key).replace("\x00", "\\u0000")
                    stack.append(f"{_path(parts)}: the key {shown!r} {problem}")
                else:
                    stack.append((item, parts + [key]))
        elif isinstance(value, list):
            stack.extend((item, parts + [i]) for i, item in reversed(list(enumerate(value))))
    return found


def _stored(info: ValidationInfo) -> bool:
    """A document the store accepted earlier is read as it was accepted (see load_study)."""
    return bool(info.context and info.context.get("stored"))


def _check_text(value: str, info: ValidationInfo) -> str:
    if not _stored(info) and (problem := text_problem(value)) is not None:
        raise ValueError(problem)
    return value


def _check_name(value: str, info: ValidationInfo) -> str:
    if not _stored(info) and (problem := name_problem(value)) is not None:
        raise ValueError(problem)
    return value


#: Free text (notes, descriptions): Unicode scalar values, no NUL.
Text = Annotated[str, AfterValidator(_check_text), JsonSchema(pattern=TEXT_PATTERN)]
#: A name: the text rule, and no control characters.
Name = Annotated[str, AfterValidator(_check_name), JsonSchema(pattern=name_pattern())]


def printable(text: str) -> str:
    """``text`` with each lone surrogate replaced by U+FFFD, so that it can be sent as UTF-8."""
    return _LONE_SURROGATE.sub("\ufffd", text)


def utf8(text: str) -> bytes:
    """``text`` as UTF-8; text stored before the rule existed (lone surrogates) as U+FFFD."""
    try:
        return text.encode("utf-8")
    except UnicodeEncodeError:
        return printable(text).encode("utf-8")
