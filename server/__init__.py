"""The study server: a FastAPI application serving the online legibility study (thesis §5.3.2).

Layout (after full-stack-fastapi-template's ``backend/app``):

- :mod:`server.settings` — the one pydantic-settings :class:`~server.settings.Settings`;
- :mod:`server.db` — engine, session factories, SQLite locking discipline, migrations;
- :mod:`server.models` — SQLAlchemy 2 typed tables; :mod:`server.schemas` — request/response
  models (Create / Public families); :mod:`server.crud` — persistence functions;
- :mod:`server.scoring` — the scoring rule, computed on the server;
- :mod:`server.app` — :func:`~server.app.create_app`, the application factory;
  :mod:`server.api` — routers (one per resource) and dependencies;
- :mod:`server.demo`, :mod:`server.bot`, :mod:`server.serve`, :mod:`server.loadtest` — the demo
  study, the synthetic participant, ``socnav serve`` and ``socnav bench server``.

The server stores no IP addresses and no user agents.
"""
