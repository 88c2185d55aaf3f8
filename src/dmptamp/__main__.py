"""``python -m dmptamp`` is the command line."""

from dmptamp.cli import main

raise SystemExit(main())
