"""tricontact: one body translating over a flexible body through three moving contact points.

The installed names map onto the checkout's top-level folders (pyproject.toml):

* :mod:`tricontact.sim` (``sim/``) -- the library: model, integrators, scenes, runner; numpy, scipy, numba.
* :mod:`tricontact.app` (``app/``) -- the viser web UI and the headless command line.
* :mod:`tricontact.assets` (``assets/``) -- the cart and transporter meshes (trimesh).

``python -m tricontact`` and the ``tricontact`` command are :func:`tricontact.app.cli.main`.
"""
