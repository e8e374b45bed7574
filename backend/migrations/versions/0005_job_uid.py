"""jobs.uid: a job's identity beyond its id, which names its run directory and is recorded there

A fresh database (or a home moved to another one) numbers jobs from 1 again; a run directory
named by the id alone would then be taken over by the new job of that number. Jobs from
before this revision keep no uid and their directories keep their names.

Revision ID: 0005
Revises: 0004
Create Date: 2026-12-18
"""

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0005"
down_revision: str | None = "0004"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    op.add_column("jobs", sa.Column("uid", sa.String(32), nullable=True))
    op.create_index("ix_jobs_uid", "jobs", ["uid"], unique=True)


def downgrade() -> None:
    op.drop_index("ix_jobs_uid", "jobs")
    with op.batch_alter_table("jobs") as batch_op:
        batch_op.drop_column("uid")
