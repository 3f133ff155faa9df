"""The ``biped`` command line: a thin pipeline over ``models``, ``gaits`` and ``ocp``."""
