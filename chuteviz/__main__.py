"""``python -m chuteviz`` runs the command-line interface."""

from chuteviz.cli import main

raise SystemExit(main())
