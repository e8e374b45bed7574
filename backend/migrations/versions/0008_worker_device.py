"""workers.queues, workers.device, workers.memory_bytes: what each worker consumes and runs on

Revision ID: 0008
Revises: 0007
Create Date: 2026-12-18
"""

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0008"
down_revision: str | None = "0007"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    op.add_column("workers", sa.Column("queues", sa.String(64), nullable=True))
    op.add_column("workers", sa.Column("device", sa.String(200), nullable=True))
    op.add_column("workers", sa.Column("memory_bytes", sa.BigInteger(), nullable=True))


def downgrade() -> None:
    with op.batch_alter_table("workers") as batch_op:
        batch_op.drop_column("memory_bytes")
        batch_op.drop_column("device")
        batch_op.drop_column("queues")
