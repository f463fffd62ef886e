"""One router per resource; each module exposes ``router`` and is listed in
:data:`server.api.main.ROUTERS`."""
