"""A system that a study or a measurement names by file name: where it is looked for and
what is refused.

The command line reads files: a name is looked for beside the document that names it, then
among the shipped examples. The API reads none but the examples: it accepts only a plain
file name (no directory part, no leading ``.``, no ``\\``), so a submission can neither read
another file nor learn whether one exists. ``.json`` may be left out of a name.
"""

from __future__ import annotations

import json
from pathlib import Path

from models.spec_errors import error_in_file, read_json_file
from models.system import FORMAT, SystemFileError, SystemSpec, parse_system

EXAMPLES_DIR = Path(__file__).resolve().parent.parent / "examples"
MAX_SYSTEM_NAME = 255  # a file name, not a path (longer names make the OS raise)


def shipped_systems(examples_dir: Path = EXAMPLES_DIR) -> list[str]:
    """The examples that are system files (not the measurements, rides and studies beside them)."""
    names = []
    for path in sorted(examples_dir.glob("*.json")):
        try:
            if json.loads(path.read_text(encoding="utf-8")).get("format") == FORMAT:
                names.append(path.name)
        except (OSError, ValueError, AttributeError):
            continue
    return names


def resolve_system_name(
    name: str, *, base_dir: Path | None, allow_paths: bool, examples_dir: Path = EXAMPLES_DIR
) -> tuple[SystemSpec, Path]:
    """The system file ``name`` refers to, parsed, and its path.

    ``allow_paths`` (the command line): ``name`` may be a path, looked up under ``base_dir``
    first; without it (the API) only a plain file name of ``examples_dir`` is accepted.
    Raises SystemFileError with lines whose field path starts at ``system``.
    """
    plain = Path(name).name == name and not name.startswith(".") and "\\" not in name
    if len(name) > MAX_SYSTEM_NAME:
        raise SystemFileError([f"system: a file name of at most {MAX_SYSTEM_NAME} characters (got {len(name)})"])
    if not plain and (base_dir is None or not allow_paths):
        raise SystemFileError([f"system: {name!r} must be a shipped example name or an inline system"])
    names = [name] if name.endswith(".json") else [name, name + ".json"]
    candidates = [base_dir / n for n in names] if base_dir is not None and allow_paths else []
    candidates += [examples_dir / Path(n).name for n in names]
    for path in candidates:
        try:
            found = path.is_file()
        except OSError:  # e.g. a path component the OS refuses
            continue
        if found:
            try:
                return parse_system(read_json_file(path)), path
            except SystemFileError as exc:
                raise SystemFileError([error_in_file(e, "system", path.name) for e in exc.errors]) from None
            except ValueError as exc:
                raise SystemFileError([f"system: could not read {path.name}: {exc}"]) from None
    raise SystemFileError(
        [f"system: no system file {name!r} (shipped systems: {', '.join(shipped_systems(examples_dir))})"]
    )
