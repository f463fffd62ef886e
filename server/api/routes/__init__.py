"""One router per resource; each module exposes ``router``, imported and listed in
:data:`server.api.main.ROUTERS`."""
