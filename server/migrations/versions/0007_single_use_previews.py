"""Preview links open one preview session unless the researcher makes them reusable:
``study_preview.reusable`` and ``study_preview.used_at`` (when its one session was opened).

Revision ID: 0007
Revises: 0006
Create Date: 2026-12-23

"""
from typing import Sequence, Union

from alembic import op
import sqlalchemy as sa


# revision identifiers, used by Alembic.
revision: str = '0007'
down_revision: Union[str, Sequence[str], None] = '0006'
branch_labels: Union[str, Sequence[str], None] = None
depends_on: Union[str, Sequence[str], None] = None


def upgrade() -> None:
    """Upgrade schema. Links made before stay usable as they were (reusable)."""
    with op.batch_alter_table('study_preview') as batch_op:
        batch_op.add_column(sa.Column('reusable', sa.Boolean(), server_default='0', nullable=False))
        batch_op.add_column(sa.Column('used_at', sa.DateTime(timezone=True), nullable=True))
    op.execute("UPDATE study_preview SET reusable = TRUE")


def downgrade() -> None:
    """Downgrade schema."""
    with op.batch_alter_table('study_preview') as batch_op:
        batch_op.drop_column('used_at')
        batch_op.drop_column('reusable')
