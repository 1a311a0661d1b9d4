"""``python -m rlocp`` runs the command-line interface."""

from rlocp.cli import main

raise SystemExit(main())
