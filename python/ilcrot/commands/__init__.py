"""Subcommands of the ``ilcrot`` command line, one module each (see :mod:`ilcrot.cli`)."""
