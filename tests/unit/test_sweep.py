"""The sweep API: a 2 x 2 grid of short runs on local processes and, where installed, on Dask."""
from concurrent.futures import ProcessPoolExecutor

import pytest

from tricontact.sim.core.errors import InputError
from tricontact.sim.sweep import SUMMARY_COLUMNS, InlineExecutor, grid_points, read_csv, sweep, write_csv

GRID = {"cart.mass": [80.0, 120.0], "initial.eta1": [-10.0, -20.0]}
#: Simulated seconds per point.
T_END = 2.0
#: Energy drift and residual the default settings keep over 2 s (README accuracy table, with margin).
DRIFT_TOL = 1e-9
RESIDUAL_TOL = 1e-12


def check_table(rows):
    assert [(r["cart.mass"], r["initial.eta1"]) for r in rows] == [(80.0, -10.0), (80.0, -20.0),
                                                                     (120.0, -10.0), (120.0, -20.0)]
    for r in rows:
        assert r["finished"], r["status"]
        assert r["t_reached"] == T_END
        assert r["energy_drift"] < DRIFT_TOL and r["max_residual"] < RESIDUAL_TOL
        assert r["X_min"] <= r["X_max"] and r["peak_fC"] > 0.0 and r["cpu_seconds"] > 0.0
    # Twice the amplitude, twice the contact force (linear plate, small motion of the cart).
    assert rows[1]["peak_fC"] == pytest.approx(2.0 * rows[0]["peak_fC"], rel=0.05)


@pytest.fixture(scope="module")
def process_rows():
    with ProcessPoolExecutor(max_workers=2) as ex:
        return sweep(GRID, executor=ex, t_end=T_END)


def test_grid_points_are_the_product_in_key_order():
    assert grid_points(GRID) == [{"cart.mass": 80.0, "initial.eta1": -10.0}, {"cart.mass": 80.0, "initial.eta1": -20.0},
                                 {"cart.mass": 120.0, "initial.eta1": -10.0},
                                 {"cart.mass": 120.0, "initial.eta1": -20.0}]
    with pytest.raises(ValueError, match="cart.mass"):
        grid_points({"cart.mass": []})


def test_sweep_on_processes(process_rows, tmp_path):
    check_table(process_rows)
    back = read_csv(write_csv(process_rows, tmp_path / "sweep.csv"))
    assert list(back[0]) == ["cart.mass", "initial.eta1", *SUMMARY_COLUMNS]
    for a, b in zip(back, process_rows):
        assert all(a[k] == b[k] for k in b if k != "status")


def test_metrics_are_columns_checked_before_any_run(process_rows, tmp_path):
    with pytest.raises(InputError, match="metric = 'max:nope': no channel 'nope'"):
        sweep(GRID, executor=InlineExecutor(), t_end=T_END, metrics=["max:nope"])
    rows = sweep(GRID, executor=InlineExecutor(), t_end=T_END, metrics=["maxabs:fC_n", "final:X"])
    for a, b in zip(rows, process_rows):       # the metrics beside the summary of the same run
        assert a["maxabs:fC_n"] <= a["peak_fC"] and a["X_min"] <= a["final:X"] <= a["X_max"]
        assert all(a[k] == b[k] for k in b if k not in ("cpu_seconds", "status"))
    back = read_csv(write_csv(rows, tmp_path / "sweep.csv"))
    assert list(back[0])[-2:] == ["maxabs:fC_n", "final:X"] and back[0]["final:X"] == rows[0]["final:X"]


def test_refused_point_is_a_row_not_an_exception():
    rows = sweep({"cart.mass": [-1.0, 100.0]}, executor=None, t_end=T_END, max_workers=1)
    assert not rows[0]["finished"] and "cart.mass" in rows[0]["status"] and rows[1]["finished"]
    with pytest.raises(InputError, match="every point of the grid"):     # none would run: refused before
        sweep({"cart.mass": [-1.0]}, executor=None, t_end=T_END, max_workers=1)


def test_sweep_on_an_in_process_dask_cluster(process_rows):
    distributed = pytest.importorskip("distributed")
    with distributed.Client(processes=False, n_workers=1, threads_per_worker=2, dashboard_address=None) as client:
        rows = sweep(GRID, executor=client.get_executor(), t_end=T_END)
    check_table(rows)
    for a, b in zip(rows, process_rows):       # same runs, same numbers, wherever they ran
        assert all(a[k] == b[k] for k in b if k not in ("cpu_seconds", "status"))
