"""The service commands' settings and database, opened with bad input said as one line
(a bad MOUNTOPT_* variable, --db or DATABASE_URL) instead of a traceback."""

from __future__ import annotations

import argparse
import re
import sys
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from .cli_common import CliError, pydantic_lines


def service_settings(args: argparse.Namespace):
    from pydantic import ValidationError

    from .settings import Settings

    overrides: dict[str, Any] = {}
    if getattr(args, "db", None):
        overrides["db"] = Path(args.db)
    if getattr(args, "auth", False):
        overrides["auth"] = True
    try:
        settings = Settings(**overrides)
    except ValidationError as exc:  # a bad MOUNTOPT_* variable: one line each, naming the variable

        def name_of(loc) -> str:  # noqa: ANN001
            if not loc:
                return "settings"
            return "--db" if loc[0] == "db" and "db" in overrides else _env_name(str(loc[0]))

        def reword(reason: str) -> str:
            return re.sub(
                r"\b[a-z][a-z0-9_]*\b", lambda m: _env_name(m[0]) if m[0] in Settings.model_fields else m[0], reason
            )

        raise CliError(pydantic_lines(exc, name_of, reword)) from None
    if getattr(args, "db", None) and settings.database_url:
        print("mountopt: --db is ignored because DATABASE_URL is set", file=sys.stderr)
    return settings


def _env_name(field: str) -> str:
    """The environment variable of a Settings field (``max_page_size`` -> ``MOUNTOPT_MAX_PAGE_SIZE``)."""
    from .settings import Settings

    info = Settings.model_fields.get(field)
    choices = getattr(getattr(info, "validation_alias", None), "choices", None)
    return str(choices[0]) if choices else f"MOUNTOPT_{field.upper()}"


def _db_label(args: argparse.Namespace, settings) -> str:  # noqa: ANN001
    """What chose the database, for the error lines: DATABASE_URL, --db or MOUNTOPT_DB."""
    if settings.database_url:
        return "DATABASE_URL"
    return "--db" if getattr(args, "db", None) else "MOUNTOPT_DB"


SQLITE_HEADER = b"SQLite format 3\x00"


def check_sqlite_file(args: argparse.Namespace, settings, *, must_exist: bool = False) -> None:  # noqa: ANN001
    """Refuse an embedded database path that is a directory or another kind of file
    (SQLite would say only "unable to open database file" or "file is not a database")."""
    if not settings.embedded:
        return
    label, path = _db_label(args, settings), Path(settings.db).expanduser()
    if path.is_dir():
        raise CliError([f"{label}: {path} is a directory, not a SQLite database file"])
    if not path.parent.is_dir() and path.parent.exists():
        raise CliError([f"{label}: {path.parent} is not a directory"])
    if not path.exists():
        if must_exist:
            raise CliError([f"{label}: {path} does not exist (`mountopt db upgrade` creates it)"])
        return
    try:
        with path.open("rb") as fh:
            head = fh.read(len(SQLITE_HEADER))
    except OSError as exc:
        raise CliError([f"{label}: cannot read {path} ({exc.strerror or exc})"]) from None
    if head and head != SQLITE_HEADER:  # an empty file is an empty database to SQLite
        raise CliError([f"{label}: {path} is not a SQLite database"])


@contextmanager
def database_errors(args: argparse.Namespace, settings):  # noqa: ANN001
    """Failures to open the database (a bad --db or DATABASE_URL, an old schema) as one line naming its source."""
    from sqlalchemy.exc import ArgumentError, DBAPIError

    from .db import DatabaseNotAtHead

    label = _db_label(args, settings)
    scheme = settings.url.partition(":")[0]
    try:
        yield
    except DatabaseNotAtHead as exc:
        raise CliError([str(exc)]) from None
    except ArgumentError:  # not a URL, or a dialect SQLAlchemy does not know
        raise CliError(
            [
                f"{label}: unsupported database {scheme!r} (use sqlite:///FILE or "
                "postgresql+psycopg://USER:PASSWORD@HOST/NAME)"
            ]
        ) from None
    except ModuleNotFoundError as exc:
        if not settings.database_url:
            raise
        raise CliError([f"{label}: the driver of {scheme!r} is not installed (no module {exc.name!r})"]) from None
    except DBAPIError as exc:
        reason = str(exc.orig).strip().splitlines()[0] if str(exc.orig).strip() else type(exc.orig).__name__
        raise CliError([f"{label}: cannot open the database ({reason})"]) from None
    except OSError as exc:  # e.g. the SQLite file's directory cannot be created (it is under a file)
        raise CliError([f"{label}: cannot open {settings.db} ({exc.strerror or exc})"]) from None


def open_checked_storage(args: argparse.Namespace, settings, *, upgrade: bool | None = None):  # noqa: ANN001
    """``app.main.open_storage`` with bad-input failures as CliError (exit 2)."""
    from .main import open_storage

    check_sqlite_file(args, settings)
    with database_errors(args, settings):
        return open_storage(settings, upgrade=upgrade)
