"""The 3D viewer inside a notebook cell.

:func:`show` starts the web UI (:func:`tricontact.app.server.create_app`, the app ``python -m tricontact``
serves) on a free port of this machine and returns a :class:`Viewer`, whose cell output is an IFrame of the
server's URL; viser's client is a web page, so the notebook embeds it as any page.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from tricontact.sim import Scene, Trajectory, load_scene

#: Height of the viewer's IFrame in the notebook, px.
IFRAME_HEIGHT = 600


@dataclass
class Viewer:
    """A running web UI shown in a notebook: ``app`` (the server and its threads) and its ``url``."""

    app: Any
    height: int = IFRAME_HEIGHT

    @property
    def url(self) -> str:
        """The viewer's address, e.g. ``http://127.0.0.1:41234/``."""
        return self.app.url

    def _repr_html_(self) -> str:
        return (f'<iframe src="{self.url}" width="100%" height="{self.height}" style="border:0"></iframe>'
                f'<div><a href="{self.url}" target="_blank">{self.url}</a> (open in a tab)</div>')

    def close(self) -> None:
        """Stop the simulation thread and the server."""
        self.app.close()


def show(what: Scene | Trajectory | str, height: int = IFRAME_HEIGHT, **app_options: Any) -> Viewer:
    """Open the 3D viewer on a scene, in the notebook cell whose output it is.

    Parameters
    ----------
    what : Scene, Trajectory or str
        The scene to run live: a :class:`~tricontact.sim.Scene`, a shipped scene's name or a TOML path, or a
        :class:`~tricontact.sim.Trajectory` (its scene, read back from the ``scene toml`` of its header, is run
        again from t = 0: the viewer simulates live, it does not replay samples).
    height : int
        Height of the IFrame, px.
    **app_options
        Passed to :func:`tricontact.app.server.create_app` (``grid``, ``time_scale``, ``playing``, ...).

    Returns
    -------
    Viewer
        Shown as the IFrame when it is a cell's last expression; ``viewer.close()`` stops it.
    """
    from tricontact.app.cli import web_ui_scene
    from tricontact.app.server import create_app

    if isinstance(what, Trajectory):
        scene = _scene_of(what)
    elif isinstance(what, Scene):
        scene = what
    else:
        scene = load_scene(what)
    app_options.setdefault("port", 0)                 # a free port: several viewers may be open
    return Viewer(create_app(web_ui_scene(scene), **app_options), height)


def _scene_of(traj: Trajectory) -> Scene:
    """The scene a trajectory was run from (its header's TOML), or its shipped scene by name."""
    import tempfile
    from pathlib import Path

    text = traj.header.get("scene toml")
    if not text:
        return load_scene(traj.header.get("scene", "paper"))
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "scene.toml"
        path.write_text(text)
        return load_scene(path)
