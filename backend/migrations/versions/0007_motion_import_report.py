"""motions.import_report and motions.source_frames: a BVH upload's quality report and its
source skeleton over time, drawn beside the retargeted clip

Revision ID: 0007
Revises: 0006
Create Date: 2026-12-20
"""

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0007"
down_revision: str | None = "0006"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    op.add_column("motions", sa.Column("import_report", sa.JSON(), nullable=True))
    op.add_column("motions", sa.Column("source_frames", sa.JSON(), nullable=True))


def downgrade() -> None:
    with op.batch_alter_table("motions") as batch_op:
        batch_op.drop_column("source_frames")
        batch_op.drop_column("import_report")
