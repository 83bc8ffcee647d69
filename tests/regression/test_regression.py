"""Regression: every shipped scene against its stored trajectory, channel by channel.

The stored files ``data/<scene>.csv`` come from ``scripts/make_regression.py`` (provenance in
each header).  The test repeats the run a file's header names (the shipped scene, its
``t_end``, ``dt_out`` and ``tol``; method, stabilisation, formulation and modes must come out
the same) and compares every channel: ``|x - ref| <= ATOL + RTOL max(|ref|, max |ref|)``, the issue's "the
regression trajectories to 1e-12".  A shipped scene without a stored file fails, so a new scene
cannot skip regression: ``python scripts/make_regression.py <scene>`` makes its file.

Measured on the 2-core development machine (OpenBLAS 0.3.31, numba 0.68.1): a re-run of every
scene is bit-identical to the first, in another process and with OPENBLAS_NUM_THREADS 1 or 2,
so a fresh run differs from its file only by the file's 16-digit rounding (<= 5e-16 relative).
The paper file, stored before the package's restructure, differs from today's run by at most
1.9e-13 (energy, 45.5 J; 2.3e-14 m in xi); paper-fast on the numpy kernel instead of numba by
1.3e-12 J in energy and 6.5e-14 in eta1 (at most 0.06 of the bound).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from tricontact.sim import available_scenes, build_model, load_scene, run
from tricontact.sim.io.trajectory import Trajectory, read_csv

DATA = Path(__file__).parent / "data"
SCENES = available_scenes()
#: Relative bound on every channel, relative to the channel's largest magnitude over the run: 1e-12, above
#: the file's rounding (5e-16) and what a harmless reordering of sums leaves (4e-15 of energy in the paper
#: file made before the restructure).  A value near one of its zero crossings is rounded on the scale of
#: the channel, not of itself: mt-truss's drive force (peak 2.25 N) moves by 1.1e-12 N at -6.2e-5 N between
#: the machine that stored the file and an AMD EPYC one, 5e-13 of its peak.
RTOL = 1e-12
#: Absolute bound on every channel, in its SI unit (m, rad, sqrt(kg) m, J, N): the issue's 1e-12, for
#: values near zero whose rounding follows the scale of what they are computed from (yaw ~4e-5 rad,
#: from a rotation of entries ~1, moved 4.8e-16 rad across the restructure).
ATOL = 1e-12
#: Header lines a fresh run must reproduce exactly: the run's settings, the method's reason, the modes.
SAME_HEADER = ("scene", "options", "method", "mode order")


def stored_path(scene: str) -> Path:
    return DATA / f"{scene}.csv"


def window(stored: Trajectory) -> dict:
    """``t_end``, ``dt_out`` and ``tol`` of the run that made ``stored``, from its ``options`` header line."""
    opts = dict(item.split("=", 1) for item in stored.header["options"].split())
    return {"t_end": float(opts["t_end"]), "dt_out": float(opts["dt_out"]), "tol": float(opts["tol"])}


def scaled_errors(fresh: Trajectory, stored: Trajectory) -> dict[str, tuple[float, float]]:
    """Per channel (all but ``t``): the worst ``|x - ref| / (ATOL + RTOL max(|ref|, peak |ref|))`` and the time (s) it occurs."""
    worst = {}
    for name in stored.names:
        if name == "t":
            continue
        ref = stored[name]
        scaled = np.abs(fresh[name] - ref) / (ATOL + RTOL * np.maximum(np.abs(ref), np.max(np.abs(ref))))
        k = int(np.argmax(scaled))
        worst[name] = (float(scaled[k]), float(stored.t[k]))
    return worst


def assert_matches(fresh: Trajectory, stored: Trajectory, what: str) -> None:
    """Same columns, same rows and sample times, every channel within the bound; else name the worst."""
    assert fresh.names == stored.names, f"{what}: channels {fresh.names} != stored {stored.names}"
    assert fresh.data.shape == stored.data.shape, f"{what}: {fresh.data.shape} samples != stored {stored.data.shape}"
    np.testing.assert_array_equal(fresh.t, stored.t, err_msg=f"{what}: sample times")
    worst = scaled_errors(fresh, stored)
    bad = {name: w for name, w in worst.items() if not w[0] <= 1.0}      # nan fails too
    if bad:
        name, (err, t) = max(bad.items(), key=lambda item: (np.nan_to_num(item[1][0], nan=np.inf)))
        k = int(np.searchsorted(stored.t, t))
        raise AssertionError(
            f"{what}: {len(bad)} channel(s) beyond ATOL + RTOL max(|ref|, peak) (ATOL {ATOL:g}, RTOL {RTOL:g}); worst {name} "
            f"at t = {t:g} s: {fresh[name][k]!r} against stored {stored[name][k]!r} ({err:.3g} x the bound); "
            "all beyond: " + ", ".join(f"{n} {e:.3g} at t = {tt:g} s" for n, (e, tt) in sorted(bad.items())))


@pytest.fixture(scope="module")
def stored_files() -> dict[str, Trajectory]:
    return {p.stem: read_csv(p) for p in sorted(DATA.glob("*.csv"))}


def test_every_shipped_scene_has_a_stored_trajectory(stored_files):
    missing = sorted(set(SCENES) - set(stored_files))
    stale = sorted(set(stored_files) - set(SCENES))
    assert not missing, (f"shipped scenes without a stored trajectory: {missing}; "
                         f"make them with python scripts/make_regression.py {' '.join(missing)}")
    assert not stale, f"stored trajectories of scenes no longer shipped: {stale}; delete them"


@pytest.mark.parametrize("scene", SCENES)
def test_stored_file_has_provenance(scene, stored_files):
    if scene not in stored_files:
        pytest.fail(f"no {stored_path(scene)}: python scripts/make_regression.py {scene}")
    stored = stored_files[scene]
    assert stored.header["provenance"].startswith("python scripts/make_regression.py"), stored.header["provenance"]
    assert stored.header["scene"] == scene, stored.header["scene"]
    assert stored.finished, stored.status
    assert "scene toml" in stored.header
    assert len(stored.t) >= 2, "a stored trajectory needs at least two samples"


@pytest.mark.parametrize("scene", SCENES)
def test_scene_matches_its_stored_trajectory(scene, stored_files):
    if scene not in stored_files:
        pytest.fail(f"no {stored_path(scene)}: python scripts/make_regression.py {scene}")
    stored = stored_files[scene]
    fresh = run(build_model(load_scene(scene)), **window(stored))
    assert fresh.finished, fresh.status
    for key in SAME_HEADER:
        assert fresh.header[key] == stored.header[key], f"{scene}: header {key!r} changed"
    assert_matches(fresh, stored, scene)


def test_a_change_beyond_the_bound_is_caught_and_named(stored_files):
    """The comparison is not vacuous: a stored file against itself passes, one sample of one channel moved
    by twice the bound fails, naming that channel and time; a change within the bound passes."""
    stored = stored_files["paper"]
    assert_matches(stored, stored, "paper against itself")
    j, k = stored.names.index("w_mid"), 7
    bound = ATOL + RTOL * abs(stored.data[k, j])
    for factor, caught in ((2.0, True), (0.5, False)):
        data = stored.data.copy()
        data[k, j] += factor * bound
        moved = Trajectory(stored.names, data, stored.status, stored.finished, stored.header)
        if caught:
            with pytest.raises(AssertionError, match=rf"worst w_mid at t = {stored.t[k]:g} s"):
                assert_matches(moved, stored, "moved")
        else:
            assert_matches(moved, stored, "moved")
    data = stored.data.copy()
    data[3, stored.names.index("energy")] = np.nan
    with pytest.raises(AssertionError, match="worst energy"):
        assert_matches(Trajectory(stored.names, data, stored.status, stored.finished, stored.header), stored, "nan")
