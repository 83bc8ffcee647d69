"""tricontact.app -- command line, headless runs and the viser web UI.

``python -m tricontact`` serves the web UI; ``python -m tricontact --headless`` runs the same
simulation loop without a server and writes a trajectory CSV and a Fig. 4 PNG.
Importing this package imports neither viser nor matplotlib.
"""
