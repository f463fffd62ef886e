"""Trial presentations: when a trial's video was first presented and by how many page loads
(``trial_assignment.presented_at``, ``presentations``, ``presentation_client_id``), and the
count copied to each response (``response.presentations``). Existing rows get 0 (not reported).

Revision ID: 0002
Revises: 0001
Create Date: 2026-12-13

"""
from typing import Sequence, Union

from alembic import op
import sqlalchemy as sa


# revision identifiers, used by Alembic.
revision: str = '0002'
down_revision: Union[str, Sequence[str], None] = '0001'
branch_labels: Union[str, Sequence[str], None] = None
depends_on: Union[str, Sequence[str], None] = None


def upgrade() -> None:
    """Upgrade schema."""
    with op.batch_alter_table('trial_assignment') as batch_op:
        batch_op.add_column(sa.Column('presented_at', sa.DateTime(timezone=True), nullable=True))
        batch_op.add_column(sa.Column('presentations', sa.Integer(), server_default='0',
                                      nullable=False))
        batch_op.add_column(sa.Column('presentation_client_id', sa.String(length=36),
                                      nullable=True))
    with op.batch_alter_table('response') as batch_op:
        batch_op.add_column(sa.Column('presentations', sa.Integer(), server_default='0',
                                      nullable=False))


def downgrade() -> None:
    """Downgrade schema."""
    with op.batch_alter_table('response') as batch_op:
        batch_op.drop_column('presentations')
    with op.batch_alter_table('trial_assignment') as batch_op:
        batch_op.drop_column('presentation_client_id')
        batch_op.drop_column('presentations')
        batch_op.drop_column('presented_at')
