"""The stage cache: each stage's key, and the run a cached stage was copied from

A stage whose key (services/run/stage_cache.py) matches a finished stage of another run is copied from
that run instead of evolved again. Stages written before this revision have no key, so they are never
handed out: their key cannot be known without the code that evolved them.

Revision ID: 0003
Revises: 0002
Create Date: 2026-12-18 02:40:00
"""

import sqlalchemy as sa
from alembic import op

revision = "0003"
down_revision = "0002"
branch_labels = None
depends_on = None


def upgrade() -> None:
    with op.batch_alter_table("stages") as batch_op:
        batch_op.add_column(sa.Column("cache_key", sa.String(length=64), nullable=True))
        batch_op.add_column(sa.Column("cached_from", sa.String(length=36), nullable=True))
        batch_op.create_index("ix_stages_cache_key", ["cache_key"], unique=False)


def downgrade() -> None:
    with op.batch_alter_table("stages") as batch_op:
        batch_op.drop_index("ix_stages_cache_key")
        batch_op.drop_column("cached_from")
        batch_op.drop_column("cache_key")
