"""``tricontact sweep``: the command end to end, resuming, its input errors, metrics, and no point lost
when a worker dies (a local process pool, and an in-process Dask cluster)."""
import csv
import math
import os
import signal
import subprocess
import sys
import threading
import time
from collections import Counter

import pytest

from tricontact.app.sweep_command import main, parse_grid
from tricontact.sim import build_model, load_scene, run
from tricontact.sim import sweep as sweep_module
from tricontact.sim.core.errors import InputError
from tricontact.sim.sweep import (MAX_RESUBMITS, InlineExecutor, check_metrics, parse_metric, read_csv,
                                  run_point, run_sweep)

#: Simulated seconds of each point where only the bookkeeping is tested (a few ms of CPU).
SHORT = "0.5"
#: Simulated seconds of each point where a worker is killed mid-sweep: long enough (a few tenths of a
#: second of CPU) that points are still running when the first row arrives.
KILL_T_END = "10"
#: Points of the sweeps that kill a worker.
KILL_GRID = "cart.mass=60:130:8"
#: Most seconds a test waits for the first row of a sweep before it gives up (a hung sweep, not a timing).
FIRST_ROW_TIMEOUT = 120.0
#: Seconds between two looks at the CSV while waiting for the first row.
POLL = 0.01


def sweep_args(out, *extra, grid=("cart.mass=80:120:3",), t_end=SHORT, metrics=("max:w_mid", "maxabs:fC_n"),
               quiet=True):
    args = ["--scene", "paper", "--t-end", t_end, "--out", str(out)] + (["--quiet"] if quiet else [])
    for g in grid:
        args += ["--grid", g]
    for m in metrics:
        args += ["--metric", m]
    return args + list(extra)


def csv_rows(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def test_command_end_to_end(tmp_path):
    """``python -m tricontact sweep``: 3 x 2 points on two processes, the CSV, definition, chart, progress."""
    out = tmp_path / "study"
    r = subprocess.run([sys.executable, "-m", "tricontact", "sweep",
                        *sweep_args(out, grid=("cart.mass=80:120:3", "initial.eta1=-10,-20"), quiet=False)],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert "6/6 points, 0 failed" in r.stderr and "6 points of 0.5 s on 2 local processes" in r.stdout
    rows = read_csv(out / "sweep.csv")
    assert sorted((r["cart.mass"], r["initial.eta1"]) for r in rows) == [
        (m, e) for m in (80, 100, 120) for e in (-20, -10)]
    assert list(rows[0])[:2] == ["cart.mass", "initial.eta1"] and list(rows[0])[-2:] == ["max:w_mid", "maxabs:fC_n"]
    for row in rows:
        assert row["finished"] and row["t_reached"] == 0.5
        assert row["max:w_mid"] < 0 and row["maxabs:fC_n"] > 0
    by = {(r["cart.mass"], r["initial.eta1"]): r for r in rows}
    # Twice the amplitude, about twice the contact force (linear plate, small motion of the cart).
    assert by[(100, -20)]["maxabs:fC_n"] == pytest.approx(2 * by[(100, -10)]["maxabs:fC_n"], rel=0.05)
    assert (out / "sweep.json").exists() and (out / "sweep.png").stat().st_size > 10_000


def test_console_script_dispatches_sweep():
    exe = os.path.join(os.path.dirname(sys.executable), "tricontact")
    r = subprocess.run([exe, "sweep", "--help"], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0 and "usage: tricontact sweep" in r.stdout and "--scheduler" in r.stdout


def test_resume_runs_only_the_missing_points(tmp_path, monkeypatch, capsys):
    out = tmp_path / "study"
    args = sweep_args(out, "--workers", "1", grid=("cart.mass=80:110:4",))
    assert main(args) == 0
    lines = (out / "sweep.csv").read_text().splitlines(keepends=True)
    assert len(lines) == 5
    # As if killed while writing the fourth row: two rows complete, the third cut short.
    (out / "sweep.csv").write_text("".join(lines[:3]) + lines[3][:20])
    calls = []

    def counting_run_point(params, **kwargs):
        calls.append(dict(params))
        return run_point(params, **kwargs)

    monkeypatch.setattr(sweep_module, "run_point", counting_run_point)
    capsys.readouterr()
    assert main(args) == 0
    assert "resuming: 2 of 4 points already" in capsys.readouterr().err
    done = [r["cart.mass"] for r in csv_rows(out / "sweep.csv")]
    assert sorted(calls, key=lambda p: p["cart.mass"]) == [{"cart.mass": 100}, {"cart.mass": 110}]
    assert sorted(done) == ["100", "110", "80", "90"]
    calls.clear()
    assert main(args) == 0 and calls == []
    assert "all 4 points already" in capsys.readouterr().out


@pytest.mark.parametrize("change,field", [
    (("--grid", "initial.eta1=-10,-20"), "grid"),
    (("--metric", "final:X"), "metrics"),
    (("--set", "initial.a1_x=9"), "set"),
])
def test_a_different_sweep_into_the_same_directory_is_refused(tmp_path, capsys, change, field):
    out = tmp_path / "study"
    assert main(sweep_args(out, "--workers", "1", grid=("cart.mass=80,90",))) == 0
    before = (out / "sweep.csv").read_text()
    capsys.readouterr()
    assert main(sweep_args(out, "--workers", "1", *change, grid=("cart.mass=80,90",))) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and f"--out = '{out}'" in err and "different sweep" in err and field in err
    assert (out / "sweep.csv").read_text() == before


@pytest.mark.parametrize("metric,needle", [
    ("w_mid", "--metric = 'w_mid': must be REDUCER:CHANNEL"),
    ("max:", "--metric = 'max:': must be REDUCER:CHANNEL"),
    ("median:w_mid", "--metric = 'median:w_mid': unknown reducer 'median'; reducers are max, min, final, mean, maxabs"),
    ("max:eta9", "--metric = 'max:eta9': no channel 'eta9'"),
    ("max:fD_n", "--metric = 'max:fD_n': no channel 'fD_n'"),
])
def test_bad_metric_is_one_line_before_any_run(tmp_path, capsys, metric, needle):
    out = tmp_path / "study"
    assert main(sweep_args(out, metrics=("max:w_mid", metric))) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and needle in err, err
    assert not out.exists()


@pytest.mark.parametrize("args,needle", [
    (["--grid", "cart.mass=1:2"], "--grid = 'cart.mass=1:2': a range must be START:STOP:N"),
    (["--grid", "cart.mass=1:2:0"], "--grid = 'cart.mass=1:2:0': N must be an integer >= 1"),
    (["--grid", "cart.mass=a:2:3"], "START must be a finite number"),
    (["--grid", "cart.mass=80,80.0"], "gives the same value twice"),
    (["--grid", "cart.mass=80", "--grid", "cart.mass=90"], "cart.mass is already an axis"),
    (["--grid", "nonsense.key=1,2"], "nonsense.key = 1: unknown key"),
    (["--grid", "cart.mass=80", "--set", "cart.mass=90"], "--set = 'cart.mass=90': sets a key that is also an axis"),
    (["--grid", "cart.mass=80", "--workers", "0"], "--workers = 0: must be at least 1"),
    (["--grid", "cart.mass=80", "--t-end", "-1"], "--t-end = -1.0: must be a positive number"),
    (["--grid", "cart.mass=80", "--scene", "nowhere.toml"], "no such scene file"),
    (["--grid", "cart.mass=80"], "the following arguments are required: --metric"),
])
def test_bad_input_is_one_line_and_exit_2(tmp_path, capsys, args, needle):
    metric = [] if "required" in needle else ["--metric", "max:X"]
    try:
        status = main(["--out", str(tmp_path / "s"), *args, *metric])
    except SystemExit as exc:          # argparse's own errors
        status = exc.code
    assert status == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and needle in err, err
    assert not (tmp_path / "s").exists()


def test_grid_ranges_and_lists():
    assert parse_grid(["cart.mass=50:200:4"]) == {"cart.mass": [50, 100, 150, 200]}
    assert parse_grid(["cart.mass=50:200:3"]) == {"cart.mass": [50.0, 125.0, 200.0]}
    assert parse_grid(["initial.eta1=-1.5:1.5:2", "solver.method=dop853,radau"]) == {
        "initial.eta1": [-1.5, 1.5], "solver.method": ["dop853", "radau"]}
    assert parse_grid(["cart.mass=100:100:1"]) == {"cart.mass": [100]}
    with pytest.raises(InputError, match="N = 1 needs START = STOP"):
        parse_grid(["cart.mass=1:2:1"])


def test_metrics_are_the_trajectory_reduced():
    traj = run(build_model(load_scene("paper")), 0.5)
    row = run_point({}, t_end=0.5, metrics=("max:w_mid", "min:fC_n", "final:X", "mean:energy", "maxabs:fA_n"))
    assert row["max:w_mid"] == traj["w_mid"].max() and row["min:fC_n"] == traj["fC_n"].min()
    assert row["final:X"] == traj["X"][-1] and row["mean:energy"] == traj["energy"].mean()
    assert row["maxabs:fA_n"] == abs(traj["fA_n"]).max()
    refused = run_point({"cart.mass": -1.0}, t_end=0.5, metrics=("max:w_mid",))
    assert not refused["finished"] and math.isnan(refused["max:w_mid"])


def test_metric_parser_errors_name_the_metric():
    assert parse_metric("maxabs:fC_n").name == "maxabs:fC_n"
    with pytest.raises(InputError, match="metric = 'peak:X': unknown reducer 'peak'"):
        parse_metric("peak:X")
    with pytest.raises(InputError, match="metric = 'X': must be REDUCER:CHANNEL"):
        parse_metric("X")
    with pytest.raises(InputError, match=r"metric = 'max:Q': no channel 'Q'.*channels are t, X"):
        check_metrics(["max:Q"], ("t", "X", "eta1", "eta2"))
    with pytest.raises(InputError, match="given twice"):
        check_metrics(["max:X", "max:X"], ("t", "X"))


def test_failed_runs_are_rows_not_retries(tmp_path):
    """A refused value and a run that stops (B1 leaves the plate at t = 0.55 s) are rows with their status."""
    out = tmp_path / "study"
    assert main(sweep_args(out, "--workers", "2", grid=("cart.mass=-1,100", "initial.cart_speed=0,20"),
                           t_end="1")) == 0
    rows = {(r["cart.mass"], r["initial.cart_speed"]): r for r in read_csv(out / "sweep.csv")}
    assert len(rows) == 4
    assert all("refused: cart.mass = -1" in rows[(-1, v)]["status"] for v in (0, 20))
    assert rows[(100, 0)]["finished"] and rows[(100, 20)]["status"].startswith("stopped at t = 0.55")
    assert not math.isnan(rows[(100, 20)]["max:w_mid"])         # reduced up to the stop


class KilledWorker(Exception):
    """Named as Dask's: what a future raises when its worker died."""


class FlakyExecutor(InlineExecutor):
    """Runs inline; the first ``deaths[key]`` submissions of a point fail as if its worker died, and a
    point with cart.mass 0 raises an ordinary exception (a bug in the run, not a dead worker)."""

    def __init__(self, deaths):
        self.deaths = dict(deaths)
        self.submitted = Counter()

    def submit(self, fn, params):
        m = params["cart.mass"]
        self.submitted[m] += 1
        if self.submitted[m] <= self.deaths.get(m, 0):
            return super().submit(_raise, KilledWorker(f"worker running cart.mass={m} died"))
        if m == 0:
            return super().submit(_raise, RuntimeError("a bug"))
        return super().submit(fn, params)


def _raise(exc):
    raise exc


def test_dead_workers_resubmit_their_points_a_bounded_number_of_times():
    points = [{"cart.mass": m} for m in (80.0, 90.0, 100.0, 0)]
    ex = FlakyExecutor({80.0: 1, 90.0: MAX_RESUBMITS, 100.0: MAX_RESUBMITS + 1})
    rows = []
    outcome = run_sweep(points, ex, t_end=0.5, on_row=lambda i, row: rows.append(i))
    assert sorted(rows) == [0, 1, 3] and list(outcome.lost) == [2] and "died 4 times" in outcome.lost[2]
    assert ex.submitted == {80.0: 2, 90.0: MAX_RESUBMITS + 1, 100.0: MAX_RESUBMITS + 1, 0: 1}
    assert outcome.resubmitted == 1 + MAX_RESUBMITS + MAX_RESUBMITS
    assert outcome.rows[0]["finished"] and outcome.rows[1]["finished"]
    assert outcome.rows[3]["status"] == "error: RuntimeError: a bug"


def kill_after_first_row(csv_path, kill):
    """Start a thread that calls ``kill()`` as soon as ``csv_path`` holds a row; returns the thread and
    a list that receives what ``kill`` returned."""
    killed = []

    def watch():
        deadline = time.monotonic() + FIRST_ROW_TIMEOUT
        while time.monotonic() < deadline:
            if csv_path.exists() and csv_path.read_text().count("\n") >= 2:
                killed.append(kill())
                return
            time.sleep(POLL)

    thread = threading.Thread(target=watch, daemon=True)
    thread.start()
    return thread, killed


def check_every_point_once(csv_path, n):
    masses = Counter(r["cart.mass"] for r in csv_rows(csv_path))
    assert len(masses) == n and set(masses.values()) == {1}, masses
    assert all(r["finished"] for r in read_csv(csv_path))


def test_local_process_killed_mid_sweep_loses_no_point(tmp_path, capsys):
    psutil = pytest.importorskip("psutil")
    out = tmp_path / "study"

    def kill():
        me = psutil.Process()
        pool = [c for c in me.children() if "resource_tracker" not in " ".join(c.cmdline())]
        os.kill(pool[0].pid, signal.SIGKILL)
        return pool[0].pid

    thread, killed = kill_after_first_row(out / "sweep.csv", kill)
    assert main(sweep_args(out, "--workers", "2", grid=(KILL_GRID,), t_end=KILL_T_END)) == 0
    thread.join()
    assert killed, "no worker was killed"
    check_every_point_once(out / "sweep.csv", 8)
    summary = capsys.readouterr().out
    assert "8 points" in summary and " 0 resubmitted" not in summary


def test_dask_worker_killed_mid_sweep_loses_no_point(tmp_path, capsys):
    """Dask's own retries off (allowed-failures 0), so that the killed worker's points come back to the
    command as KilledWorker and are resubmitted by it."""
    distributed = pytest.importorskip("distributed")
    import dask

    out = tmp_path / "study"
    with dask.config.set({"distributed.scheduler.allowed-failures": 0}), \
            distributed.LocalCluster(processes=True, n_workers=2, threads_per_worker=1,
                                     dashboard_address=None) as cluster, distributed.Client(cluster) as client:
        pids = client.run(os.getpid)

        def kill():
            busy = [w for w, keys in client.processing().items() if keys] or list(pids)
            os.kill(pids[busy[0]], signal.SIGKILL)
            return busy[0]

        thread, killed = kill_after_first_row(out / "sweep.csv", kill)
        status = main(sweep_args(out, "--scheduler", cluster.scheduler_address, grid=(KILL_GRID,), t_end=KILL_T_END))
        thread.join()
    assert status == 0 and killed, "no worker was killed"
    check_every_point_once(out / "sweep.csv", 8)
    summary = capsys.readouterr().out
    assert "on the Dask cluster at tcp://" in summary and " 0 resubmitted" not in summary


def test_sweep_command_imports_no_dask_without_a_scheduler(tmp_path):
    code = ("import sys; from tricontact.app.sweep_command import main; "
            "main(['--grid', 'cart.mass=80', '--metric', 'max:X', '--out', sys.argv[1], '--t-end', '0.5', "
            "'--workers', '1', '--quiet', '--no-plot']); print('distributed' in sys.modules, 'viser' in sys.modules)")
    r = subprocess.run([sys.executable, "-c", code, str(tmp_path / "s")], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip().splitlines()[-1] == "False False"


def test_exit_status_of_bad_input_is_the_cli_s():
    from tricontact.app import cli, sweep_command
    assert sweep_command.EXIT_BAD_INPUT == cli.EXIT_BAD_INPUT
