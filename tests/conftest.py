"""Shared fixtures: the paper scene's model and its assembled initial state."""
import pytest

from tricontact.sim import build_model, load_scene
from tricontact.sim.dynamics.assembly import assemble


@pytest.fixture(scope="session")
def paper_scene():
    return load_scene("paper")


@pytest.fixture(scope="session")
def paper_model(paper_scene):
    return build_model(paper_scene)


@pytest.fixture(scope="session")
def paper_y0(paper_model):
    y0, _ = assemble(paper_model)
    y0.setflags(write=False)
    return y0


def random_state(model, rng, scale=1.0):
    """A generic (off-manifold) state near the paper's, for pointwise derivative checks."""
    y0, _ = assemble(model)
    y = y0.copy()
    lay = model.layout
    n = model.n_coords
    y[lay.q] += scale * rng.normal(0, [0.3] * 3 + [0.05] * 3 + [3.0] * (n - 6))
    y[lay.v] = scale * rng.normal(0, [0.2] * 3 + [0.02] * 3 + [2.0] * (n - 6))
    y[lay.xi] += scale * rng.normal(0, 0.3, lay.n_xi)
    return y
