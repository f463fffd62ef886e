"""Interaction trials a crash left running are closed as ``interrupted`` at the next start
(their recorded rows kept, the trial runnable again): the trial status check admits it.

Revision ID: 0006
Revises: 0005
Create Date: 2026-12-23

"""
from typing import Sequence, Union

from alembic import op


# revision identifiers, used by Alembic.
revision: str = '0006'
down_revision: Union[str, Sequence[str], None] = '0005'
branch_labels: Union[str, Sequence[str], None] = None
depends_on: Union[str, Sequence[str], None] = None

_OLD = "status IN ('pending', 'running', 'done', 'stopped')"
_NEW = "status IN ('pending', 'running', 'done', 'stopped', 'interrupted')"


def _replace_status_check(check: str) -> None:
    with op.batch_alter_table('interaction_trial') as batch_op:
        batch_op.drop_constraint('status', type_='check')
        batch_op.create_check_constraint('status', check)


def upgrade() -> None:
    """Upgrade schema."""
    _replace_status_check(_NEW)


def downgrade() -> None:
    """Downgrade schema: interrupted trials become stopped ones (what a rerun treats alike)."""
    op.execute("UPDATE interaction_trial SET status = 'stopped' WHERE status = 'interrupted'")
    _replace_status_check(_OLD)
