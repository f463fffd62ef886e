"""Participant identity and refused answers: the resume secret's hash, identity conflicts and a
researcher's release on ``participant``; the ``quarantined_answer`` table (answers the server
refused, reported by the page instead of being dropped). Existing participants get no secret:
they resume with their Prolific SESSION_ID, or after a researcher releases them.

Revision ID: 0003
Revises: 0002
Create Date: 2026-12-16

"""
from typing import Sequence, Union

from alembic import op
import sqlalchemy as sa


# revision identifiers, used by Alembic.
revision: str = '0003'
down_revision: Union[str, Sequence[str], None] = '0002'
branch_labels: Union[str, Sequence[str], None] = None
depends_on: Union[str, Sequence[str], None] = None


def upgrade() -> None:
    """Upgrade schema."""
    with op.batch_alter_table('participant') as batch_op:
        batch_op.add_column(sa.Column('resume_secret_hash', sa.String(length=64), nullable=True))
        batch_op.add_column(sa.Column('identity_conflicts', sa.Integer(), server_default='0',
                                      nullable=False))
        batch_op.add_column(sa.Column('last_conflict_at', sa.DateTime(timezone=True),
                                      nullable=True))
        batch_op.add_column(sa.Column('released_until', sa.DateTime(timezone=True),
                                      nullable=True))
        batch_op.create_index(batch_op.f('ix_participant_resume_secret_hash'),
                              ['resume_secret_hash'], unique=False)
    op.create_table(
        'quarantined_answer',
        sa.Column('id', sa.Integer(), nullable=False),
        sa.Column('participant_id', sa.Integer(), nullable=False),
        sa.Column('client_answer_id', sa.String(length=64), nullable=False),
        sa.Column('trial_index', sa.Integer(), nullable=True),
        sa.Column('status_code', sa.Integer(), nullable=False),
        sa.Column('detail', sa.Text(), nullable=False),
        sa.Column('body', sa.JSON(), nullable=False),
        sa.Column('reported_at', sa.DateTime(timezone=True), nullable=False),
        sa.ForeignKeyConstraint(['participant_id'], ['participant.id'],
                                name=op.f('fk_quarantined_answer_participant_id_participant'),
                                ondelete='CASCADE'),
        sa.PrimaryKeyConstraint('id', name=op.f('pk_quarantined_answer')),
        sa.UniqueConstraint('participant_id', 'client_answer_id',
                            name=op.f('uq_quarantined_answer_participant_id_client_answer_id')),
    )
    with op.batch_alter_table('quarantined_answer') as batch_op:
        batch_op.create_index(batch_op.f('ix_quarantined_answer_participant_id'),
                              ['participant_id'], unique=False)


def downgrade() -> None:
    """Downgrade schema."""
    with op.batch_alter_table('quarantined_answer') as batch_op:
        batch_op.drop_index(batch_op.f('ix_quarantined_answer_participant_id'))
    op.drop_table('quarantined_answer')
    with op.batch_alter_table('participant') as batch_op:
        batch_op.drop_index(batch_op.f('ix_participant_resume_secret_hash'))
        batch_op.drop_column('released_until')
        batch_op.drop_column('last_conflict_at')
        batch_op.drop_column('identity_conflicts')
        batch_op.drop_column('resume_secret_hash')
