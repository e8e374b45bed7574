"""checkpoint retention: arrival order and evaluation of each checkpoint

Revision ID: 0003
Revises: 0002
Create Date: 2026-12-15
"""

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0003"
down_revision: str | None = "0002"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    # plain ADD COLUMNs (a NOT NULL one with a default): SQLite need not copy the table and
    # its checkpoint bytes, as a batch alteration would
    op.add_column("checkpoints", sa.Column("seq", sa.Integer(), nullable=False, server_default="0"))
    op.add_column("checkpoints", sa.Column("eval_value", sa.Float(), nullable=True))
    # rows stored before retention existed: their rank by step within the job
    op.execute(
        "UPDATE checkpoints SET seq = (SELECT COUNT(*) FROM checkpoints AS c "
        "WHERE c.job_id = checkpoints.job_id AND c.step <= checkpoints.step)"
    )


def downgrade() -> None:
    with op.batch_alter_table("checkpoints") as batch_op:
        batch_op.drop_column("eval_value")
        batch_op.drop_column("seq")
