"""``python -m tricontact.app`` (the same as ``python -m tricontact``): see :func:`tricontact.app.cli.main`."""
from tricontact.app.cli import main_and_exit

if __name__ == "__main__":
    main_and_exit()
