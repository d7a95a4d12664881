"""Deleted study ids, so that none is given to another study.

SQLite gives a new row the largest rowid + 1, so deleting the newest study handed its id to
the next one, and old links opened the new study. The ids of deleted studies are kept here;
on SQLite a new study's id is allocated past them (app.storage.Storage.create_study), and
PostgreSQL's identity sequence never goes back anyway.

Revision ID: 0004
Revises: 0003
Create Date: 2026-12-17
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op

from app.orm import UTCDateTime

revision = "0004"
down_revision = "0003"
branch_labels = None
depends_on = None


def upgrade() -> None:
    op.create_table(
        "deleted_studies",
        sa.Column("id", sa.Integer(), autoincrement=False, nullable=False),
        sa.Column("owner", sa.String(200), nullable=False),
        sa.Column("deleted_at", UTCDateTime(), nullable=False),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_deleted_studies")),
    )


def downgrade() -> None:
    op.drop_table("deleted_studies")
