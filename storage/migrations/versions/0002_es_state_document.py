"""ES state as one opaque document plus the strategy's name

The (μ,λ)-ES state was spread over columns (es_generation, parents, sigmas, best_genome, best_sigma,
best_fitness, best_generation), so a second strategy needed a migration of its own. Each row's state
becomes one document of format swarmevo.es-state/1 (services/es/document.py; the layout is repeated here
because a migration must keep working whatever the code does later), written by strategy "mu-lambda".

Revision ID: 0002
Revises: 0001
Create Date: 2026-12-15 07:10:00
"""

import io
import math

import numpy as np
import sqlalchemy as sa
from alembic import op

revision = "0002"
down_revision = "0001"
branch_labels = None
depends_on = None

FORMAT = "swarmevo.es-state/1"
OLD = ("es_generation", "parents", "sigmas", "best_genome", "best_sigma", "best_fitness", "best_generation")
KEY = 'run_id, stage, "index"'


def _document(generation, parents, sigmas, best_genome, best_sigma, best_fitness, best_generation) -> bytes:
    mu = len(sigmas) // 8
    buf = io.BytesIO()
    np.savez(
        buf,
        format=np.array(FORMAT),
        strategy=np.array("mu-lambda"),
        parents=np.frombuffer(parents, dtype="<f8").astype(np.float64).reshape(mu, -1),
        sigmas=np.frombuffer(sigmas, dtype="<f8").astype(np.float64),
        best_genome=np.frombuffer(best_genome, dtype="<f8").astype(np.float64),
        generation=np.array(generation, dtype=np.int64),
        best_sigma=np.array(float(best_sigma)),
        best_fitness=np.array(-math.inf if best_fitness is None else float(best_fitness)),
        best_generation=np.array(best_generation, dtype=np.int64),
    )
    return buf.getvalue()


def upgrade() -> None:
    with op.batch_alter_table("generations") as batch_op:
        batch_op.add_column(sa.Column("strategy", sa.String(length=32), nullable=True))
        batch_op.add_column(sa.Column("state", sa.LargeBinary(), nullable=True))
    conn = op.get_bind()
    keys = conn.execute(sa.text(f"SELECT {KEY} FROM generations")).fetchall()
    for run_id, stage, index in keys:  # one row at a time: a paper-sized run holds hundreds of MB of state
        row = conn.execute(
            sa.text(f'SELECT {", ".join(OLD)} FROM generations WHERE run_id = :r AND stage = :s AND "index" = :i'),
            {"r": run_id, "s": stage, "i": index},
        ).one()
        conn.execute(
            sa.text(
                "UPDATE generations SET strategy = 'mu-lambda', state = :d WHERE run_id = :r AND "
                'stage = :s AND "index" = :i'
            ),
            {"d": _document(*row), "r": run_id, "s": stage, "i": index},
        )
    with op.batch_alter_table("generations") as batch_op:
        for name in OLD:
            batch_op.drop_column(name)
        batch_op.alter_column("strategy", existing_type=sa.String(length=32), nullable=False)
        batch_op.alter_column("state", existing_type=sa.LargeBinary(), nullable=False)


def downgrade() -> None:
    conn = op.get_bind()
    other = conn.execute(sa.text("SELECT COUNT(*) FROM generations WHERE strategy != 'mu-lambda'")).scalar()
    if other:
        raise RuntimeError(
            f"{other} generations were evolved by another strategy than mu-lambda, which revision "
            "0001 cannot store; delete those runs before downgrading"
        )
    with op.batch_alter_table("generations") as batch_op:
        batch_op.add_column(sa.Column("es_generation", sa.Integer(), nullable=True))
        for name in ("parents", "sigmas", "best_genome"):
            batch_op.add_column(sa.Column(name, sa.LargeBinary(), nullable=True))
        batch_op.add_column(sa.Column("best_sigma", sa.Float(), nullable=True))
        batch_op.add_column(sa.Column("best_fitness", sa.Float(), nullable=True))
        batch_op.add_column(sa.Column("best_generation", sa.Integer(), nullable=True))
    keys = conn.execute(sa.text(f"SELECT {KEY} FROM generations")).fetchall()
    for run_id, stage, index in keys:
        blob = conn.execute(
            sa.text('SELECT state FROM generations WHERE run_id = :r AND stage = :s AND "index" = :i'),
            {"r": run_id, "s": stage, "i": index},
        ).scalar_one()
        with np.load(io.BytesIO(blob), allow_pickle=False) as z:
            best = float(z["best_fitness"])
            values = {
                "g": int(z["generation"]),
                "p": z["parents"].astype("<f8").tobytes(),
                "sg": z["sigmas"].astype("<f8").tobytes(),
                "b": z["best_genome"].astype("<f8").tobytes(),
                "bs": float(z["best_sigma"]),
                "bf": best if math.isfinite(best) else None,
                "bg": int(z["best_generation"]),
            }
        conn.execute(
            sa.text(
                "UPDATE generations SET es_generation = :g, parents = :p, sigmas = :sg, best_genome = :b, "
                "best_sigma = :bs, best_fitness = :bf, best_generation = :bg WHERE run_id = :r AND "
                'stage = :s AND "index" = :i'
            ),
            {**values, "r": run_id, "s": stage, "i": index},
        )
    with op.batch_alter_table("generations") as batch_op:
        batch_op.drop_column("strategy")
        batch_op.drop_column("state")
        for name in ("es_generation", "parents", "sigmas", "best_genome", "best_sigma", "best_generation"):
            batch_op.alter_column(name, nullable=False)
