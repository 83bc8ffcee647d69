"""``python -m tricontact``: the web UI on the paper scene, or ``--headless`` runs (:mod:`tricontact.app.cli`)."""
from tricontact.app.cli import main

if __name__ == "__main__":
    raise SystemExit(main())
