"""Regression: the paper scene against a stored 20 s trajectory, channel by channel.

The stored file comes from ``scripts/make_regression.py`` (provenance in its header).
Each channel's error is scaled by its tolerance, ``|x - ref| / (atol + rtol |ref|)``,
and must stay below 1.  The default tolerance's global error is ~1e-12 m (README
accuracy table), so these bounds sit about 1000x above the expected differences.
"""
from pathlib import Path

import numpy as np
import pytest

from tricontact.sim import run
from tricontact.sim.io.trajectory import read_csv

DATA = Path(__file__).parent / "data" / "paper_20s.csv"
#: Relative tolerance on every channel.
RTOL = 1e-8
#: Absolute tolerance by channel family (units of the channel).
ATOL = {"position": 1e-9, "angle": 1e-10, "eta": 1e-8, "energy": 1e-8, "force": 1e-8}


def family(name: str) -> str | None:
    if name in ("X", "Y", "Z", "w_mid") or name.startswith("xi"):
        return "position"
    if name in ("roll", "pitch", "yaw"):
        return "angle"
    if name.startswith("eta"):
        return "eta"
    if name == "energy":
        return "energy"
    if name.startswith("f"):
        return "force"
    return None                                # t and residual are not compared


@pytest.fixture(scope="module")
def stored():
    return read_csv(DATA)


def test_stored_file_has_provenance(stored):
    assert stored.header["provenance"].startswith("python scripts/make_regression.py")
    assert stored.finished, stored.status
    assert "scene toml" in stored.header


def test_paper_scene_matches_the_stored_trajectory(paper_model, stored):
    dt = float(stored.t[1] - stored.t[0])
    traj = run(paper_model, t_end=float(stored.t[-1]), dt_out=dt)
    assert traj.names == stored.names
    np.testing.assert_array_equal(traj.t, stored.t)
    worst = {}
    for name in traj.names:
        fam = family(name)
        if fam is None:
            continue
        scaled = np.abs(traj[name] - stored[name]) / (ATOL[fam] + RTOL * np.abs(stored[name]))
        worst[name] = float(scaled.max())
    bad = {k: v for k, v in worst.items() if v >= 1.0}
    assert not bad, f"channels beyond tolerance (scaled error): {bad}"
