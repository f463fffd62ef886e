"""HTTP layer: :mod:`server.api.main` (the router list), :mod:`server.api.deps` (dependencies)
and :mod:`server.api.routes` (one router per resource)."""
