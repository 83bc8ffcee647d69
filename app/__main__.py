"""``python -m tricontact.app`` (the same as ``python -m tricontact``): see :func:`tricontact.app.cli.main`."""
from tricontact.app.cli import main

if __name__ == "__main__":
    raise SystemExit(main())
