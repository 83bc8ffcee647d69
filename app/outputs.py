"""Output paths checked before a run: a file or directory that cannot be written is bad input, found
before any step (one line naming the option and the path, exit 2), not a traceback after the run."""
from __future__ import annotations

import os
from pathlib import Path

from tricontact.sim import InputError


def _nearest_existing(path: Path) -> Path:
    """``path`` or its nearest ancestor that exists (the current directory for a relative path's root)."""
    path = path if path.is_absolute() else Path.cwd() / path
    for p in (path, *path.parents):
        if os.path.lexists(p):
            return p
    return Path(path.anchor)


def check_writable(option: str, path: str | Path, directory: bool = False) -> None:
    """Raise :class:`InputError` on ``option`` unless ``path`` can be written: an existing file (or, with
    ``directory``, directory) that is writable, or a path whose nearest existing ancestor is a writable
    directory (the run creates what is missing)."""
    path = Path(path)
    if os.path.lexists(path):
        if directory and not path.is_dir():
            raise InputError(option, str(path), "is not a directory")
        if not directory and path.is_dir():
            raise InputError(option, str(path), "is a directory, not a file")
        if not os.access(path, os.W_OK):
            raise InputError(option, str(path), "cannot be written (no write permission)")
        return
    base = _nearest_existing(path.parent if not directory else path)
    if not base.is_dir():
        raise InputError(option, str(path), f"cannot be written: {base} is not a directory")
    if not os.access(base, os.W_OK | os.X_OK):
        raise InputError(option, str(path), f"cannot be written: no write permission in {base}")
