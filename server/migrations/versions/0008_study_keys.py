"""Researcher-made keys that mark participants as pilots or bots (``study_key``): a participant
can no longer mark itself ``bot`` or ``pilot`` and so leave the analysis.

Revision ID: 0008
Revises: 0007
Create Date: 2026-12-23

"""
from typing import Sequence, Union

from alembic import op
import sqlalchemy as sa


# revision identifiers, used by Alembic.
revision: str = '0008'
down_revision: Union[str, Sequence[str], None] = '0007'
branch_labels: Union[str, Sequence[str], None] = None
depends_on: Union[str, Sequence[str], None] = None


def upgrade() -> None:
    """Upgrade schema."""
    op.create_table(
        'study_key',
        sa.Column('id', sa.Integer(), nullable=False),
        sa.Column('study_id', sa.Integer(), nullable=False),
        sa.Column('kind', sa.String(length=8), nullable=False),
        sa.Column('token_hash', sa.String(length=64), nullable=False),
        sa.Column('created_by', sa.String(length=64), nullable=True),
        sa.Column('created_at', sa.DateTime(timezone=True), nullable=False),
        sa.CheckConstraint("kind IN ('pilot', 'bot')", name=op.f('ck_study_key_kind')),
        sa.ForeignKeyConstraint(['study_id'], ['study.id'],
                                name=op.f('fk_study_key_study_id_study'), ondelete='CASCADE'),
        sa.PrimaryKeyConstraint('id', name=op.f('pk_study_key')),
        sa.UniqueConstraint('token_hash', name=op.f('uq_study_key_token_hash')),
    )
    op.create_index(op.f('ix_study_key_study_id'), 'study_key', ['study_id'])


def downgrade() -> None:
    """Downgrade schema."""
    op.drop_index(op.f('ix_study_key_study_id'), table_name='study_key')
    op.drop_table('study_key')
