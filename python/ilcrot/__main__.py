"""``python -m ilcrot`` runs the command line, as ``ilcrot`` does."""

from ilcrot.cli import main

raise SystemExit(main())
