"""``python -m app``: see :func:`app.cli.main`."""
import sys

from app.cli import main

sys.exit(main())
