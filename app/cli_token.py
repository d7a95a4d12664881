"""``mountopt token create|list|revoke``: the bearer API tokens of the service.

- ``mountopt token create --name N [--read-only]`` prints the new token once (only its
  SHA-256 is stored: it cannot be shown again; lost means revoke and create anew);
- ``mountopt token list`` shows name, access, creation and last use (never the token);
- ``mountopt token revoke --name N`` deletes it; requests with it get 401 at once. The
  studies stay, owned by the name: a new token created with the same name owns them again
  (that is how a token is rotated).

The database is DATABASE_URL or ``--db`` (the SQLite default), as for ``mountopt serve``.
Tokens only matter when the API runs with auth on (``MOUNTOPT_AUTH=1`` or ``serve --auth``).
"""

from __future__ import annotations

import argparse
import sys

from .cli_common import CliError
from .cli_database import open_checked_storage, service_settings


def _storage(args: argparse.Namespace):
    return open_checked_storage(args, service_settings(args))  # the embedded SQLite default upgrades itself


def _check_name(name: str) -> None:
    """Before the database is opened: the storage's own rule (app/storage.py)."""
    from .storage import token_name_error

    if (problem := token_name_error(name.strip())) is not None:
        raise CliError([f"--name: {problem}"])


def cmd_token(args: argparse.Namespace) -> int:
    from .storage import TokenNameTaken

    if args.token_command == "create":
        _check_name(args.name)
    storage = _storage(args)
    try:
        if args.token_command == "create":
            try:
                token = storage.create_token(args.name, read_only=args.read_only)
            except (TokenNameTaken, ValueError) as exc:
                print(f"mountopt: --name: {exc}", file=sys.stderr)
                return 2
            access = "read-only" if args.read_only else "read-write"
            print(token)
            print(
                f"mountopt: created {access} token {args.name.strip()!r}; it is shown only this once "
                f"(send it as 'Authorization: Bearer <token>')",
                file=sys.stderr,
            )
            return 0
        if args.token_command == "list":
            rows = storage.list_tokens()
            if not rows:
                print("no API tokens (create one with `mountopt token create --name NAME`)")
            for row in rows:
                used = row.last_used_at.isoformat(timespec="seconds") if row.last_used_at else "never"
                print(
                    f"{row.name}\t{'read-only' if row.read_only else 'read-write'}\t"
                    f"created {row.created_at.isoformat(timespec='seconds')}\tlast used {used}"
                )
            return 0
        if storage.revoke_token(args.name):
            print(f"mountopt: revoked token {args.name!r}")
            return 0
        print(f"mountopt: --name: no token named {args.name!r}", file=sys.stderr)
        return 2
    finally:
        storage.dispose()


def register(subparsers) -> None:  # noqa: ANN001
    tok = subparsers.add_parser("token", help="create, list and revoke bearer API tokens")
    sub = tok.add_subparsers(dest="token_command", required=True)
    create = sub.add_parser("create", help="create a token and print it (once)")
    create.add_argument("--name", required=True, help="the token's name; it owns the studies it submits")
    create.add_argument("--read-only", action="store_true", help="may read, may not submit, cancel or delete")
    lst = sub.add_parser("list", help="list the tokens (names, never the tokens)")
    revoke = sub.add_parser("revoke", help="delete a token")
    revoke.add_argument("--name", required=True)
    for p in (create, lst, revoke):
        p.add_argument("--db", help="SQLite file when DATABASE_URL is not set")
        p.set_defaults(func=cmd_token)
