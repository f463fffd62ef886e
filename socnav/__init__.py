"""The ``socnav`` command line: the user-facing layer above ``planners`` and ``studies``."""
