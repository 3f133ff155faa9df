"""The ``biped`` command line: a thin pipeline over ``models``, ``gaits`` and ``ocp``."""

#: The command line of the running ``biped`` command (set by biped.cli.main), recorded in
#: every result's provenance.
COMMAND: list[str] | None = None
