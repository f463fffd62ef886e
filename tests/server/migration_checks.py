"""Migration assertions shared by the SQLite and PostgreSQL tests."""

from __future__ import annotations

from typing import Any

from alembic import command
from alembic.script import ScriptDirectory

from server.db import alembic_config, current_revision, upgrade


def head() -> str:
    """The newest Alembic revision."""
    return ScriptDirectory.from_config(alembic_config("sqlite://")).get_current_head()


def assert_downgrades_to_base_and_back(url: str, database: Any) -> None:
    """Downgrade the migrated database at ``url`` to base (only Alembic's table is left), then
    upgrade it to head again; disposes ``database``."""
    try:
        config = alembic_config(url)
        with database.engine.connect() as connection:
            config.attributes["connection"] = connection
            command.downgrade(config, "base")
            connection.commit()
        assert set(database.table_names()) == {"alembic_version"}
    finally:
        database.dispose()
    upgrade(url)
    assert current_revision(url) == head()
