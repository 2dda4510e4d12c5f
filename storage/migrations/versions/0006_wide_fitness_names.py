"""A champion's fitness names as wide as a document's weighted sum

An experiment document may train a node on a weighted sum of accounting terms, named like
``sum:coverage=0.1,sum_d_ir=1.0,sum_d_rp=0.1``; the champions table kept 8 characters (F1, F2, F_ex …).
SQLite does not enforce a declared length, so nothing changes there; PostgreSQL's ``varchar(8)`` refused such
a champion, so its two columns become ``varchar(400)``.

Revision ID: 0006
Revises: 0005
Create Date: 2026-12-22 05:00:00
"""

import sqlalchemy as sa
from alembic import op

revision = "0006"
down_revision = "0005"
branch_labels = None
depends_on = None

COLUMNS = ("fitness_function", "final_fitness")


def upgrade() -> None:
    if op.get_bind().dialect.name != "postgresql":
        return
    for column in COLUMNS:
        op.alter_column("champions", column, existing_type=sa.String(8), type_=sa.String(400), existing_nullable=False)


def downgrade() -> None:
    if op.get_bind().dialect.name != "postgresql":
        return
    for column in COLUMNS:
        op.alter_column("champions", column, existing_type=sa.String(400), type_=sa.String(8), existing_nullable=False)
