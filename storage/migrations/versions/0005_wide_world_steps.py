"""A run's world steps as 64-bit integers on PostgreSQL

A paper-sized composite run takes more than 2**31 world steps. SQLite stores every integer in up to 64 bits
whatever the declared type, so nothing changes there (and its tables are not rebuilt); PostgreSQL's
``integer`` is 32 bits, so its two columns become ``bigint``.

Revision ID: 0005
Revises: 0004
Create Date: 2026-12-22 01:30:00
"""

import sqlalchemy as sa
from alembic import op

revision = "0005"
down_revision = "0004"
branch_labels = None
depends_on = None

COLUMNS = ("world_steps_done", "world_steps_total")


def upgrade() -> None:
    if op.get_bind().dialect.name != "postgresql":
        return
    for column in COLUMNS:
        op.alter_column("runs", column, existing_type=sa.Integer(), type_=sa.BigInteger(), existing_nullable=False)


def downgrade() -> None:
    if op.get_bind().dialect.name != "postgresql":
        return
    for column in COLUMNS:
        op.alter_column("runs", column, existing_type=sa.BigInteger(), type_=sa.Integer(), existing_nullable=False)
