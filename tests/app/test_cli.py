"""The headless command: files, header, status line, summary, exit codes."""
import subprocess
import sys

import numpy as np
import pytest

from tricontact.sim.io.trajectory import read_csv

REQUIRED = "t,X,Y,Z,roll,pitch,yaw,w_mid,xi1,xi2,xi3,xi4,eta1,eta2,eta3,eta4,energy,residual".split(",")
FORCES = [f"f{p}_{c}" for p in "ABC" for c in "xyz"] + ["fA_n", "fB_n", "fC_n"]


def cli(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "tricontact", *args], capture_output=True, text=True,
                          timeout=120, cwd=cwd)


def test_headless_run_writes_csv_and_figure(tmp_path):
    out = tmp_path / "run.csv"
    r = cli("--headless", "--t-end", "2", "--out", str(out))
    assert r.returncode == 0, r.stderr
    assert f"wrote {out}" in r.stdout and f"wrote {out.with_suffix('.png')}" in r.stdout
    assert "energy drift" in r.stdout and "largest residual" in r.stdout and "cpu" in r.stdout
    lines = out.read_text().splitlines()
    header = next(line for line in lines if not line.startswith("#"))
    assert " " not in header
    cols = header.split(",")
    assert cols[:len(REQUIRED)] == REQUIRED and cols[-12:] == FORCES
    assert lines[-1].startswith("# status: finished at t = 2 s")
    traj = read_csv(out)
    assert len(traj.t) == 21 and traj.header["scene"] == "paper"
    assert "tricontact" in traj.header and "options" in traj.header
    assert out.with_suffix(".png").stat().st_size > 10_000
    r = cli("--headless", "--t-end", "1", "--dt-out", "0.5", "--modes", "9", "--out", str(out))
    assert r.returncode == 0 and f"replaced {out}" in r.stdout
    assert "warning" in r.stderr and "drops mode (1, 4)" in r.stderr
    assert len(read_csv(out).t) == 3 and "eta9" in read_csv(out).names


@pytest.mark.parametrize("args,needle", [
    (["--set", "cart.mass=-1"], "cart.mass = -1"),
    (["--set", "plate.poisson_ratio=0.7"], "plate.poisson_ratio = 0.7"),
    (["--set", "initial.eta1=1e6"], "initial.eta1 = 1000000.0"),
    (["--scene", "nowhere.toml"], "no such scene file"),
    (["--set", "nonsense"], "KEY=VALUE"),
    (["--tol", "0"], "solver.tol = 0.0"),
    (["--columns", "X,zeta*"], "--columns = 'zeta*': matches no column"),
])
def test_bad_input_is_one_line_and_exit_2(tmp_path, args, needle):
    r = cli("--headless", "--t-end", "1", "--out", str(tmp_path / "x.csv"), *args)
    assert r.returncode == 2
    assert "Traceback" not in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and needle in r.stderr, r.stderr


def test_stopped_run_keeps_its_samples_and_exits_1(tmp_path):
    out = tmp_path / "stop.csv"
    r = cli("--headless", "--t-end", "20", "--set", "initial.cart_speed=1.0", "--out", str(out))
    assert r.returncode == 1
    assert "left the plate" in r.stderr
    traj = read_csv(out)
    assert not traj.finished and traj.status.startswith("stopped at t = 11.0")
    assert 10.9 <= traj.t[-1] <= 11.1


@pytest.mark.parametrize("sig,code", [("SIGINT", 130), ("SIGTERM", 143)])
def test_interrupted_run_writes_what_it_has(tmp_path, sig, code):
    import signal
    import time

    out = tmp_path / "long.csv"
    proc = subprocess.Popen([sys.executable, "-m", "tricontact", "--headless", "--t-end", "100000", "--out", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.time() + 60
        line = ""
        while "t =" not in line and time.time() < deadline:     # progress lines: the run is under way
            line = proc.stderr.readline()
        proc.send_signal(getattr(signal, sig))
        stdout, stderr = proc.communicate(timeout=60)
    finally:
        proc.kill()
    assert proc.returncode == code, stderr
    traj = read_csv(out)
    assert not traj.finished
    assert traj.status.startswith("interrupted at t = ") and f"{sig} received" in traj.status
    assert len(traj.t) > 10 and traj.t[-1] < 100000
    assert not list(tmp_path.glob(".*partial"))


def test_columns_restrict_the_csv_not_the_run(tmp_path):
    """--columns writes t and the chosen columns only, the same values as a full run's."""
    full, part = tmp_path / "full.csv", tmp_path / "part.csv"
    for out, extra in ((full, ()), (part, ("--columns", "X,w_mid,f?_n,eta[12]"))):
        r = cli("--headless", "--t-end", "1", "--no-plot", "--out", str(out), *extra)
        assert r.returncode == 0, r.stderr
    a, b = read_csv(full), read_csv(part)
    assert b.names == ("t", "X", "w_mid", "eta1", "eta2", "fA_n", "fB_n", "fC_n")
    for name in b.names:
        np.testing.assert_array_equal(a[name], b[name])


def test_fe_basis_from_the_command_line(tmp_path):
    out = tmp_path / "fe.csv"
    r = cli("--headless", "--basis", "fe", "--fe-elements", "4", "--t-end", "0.5", "--no-plot", "--out", str(out))
    assert r.returncode == 0, r.stderr
    assert "basis = \"fe\"" in read_csv(out).header["scene toml"]
    # (the web UI draws FE scenes too: tests/app/test_presets.py)


def test_a_trig_step_beyond_h_omega_pi_gets_the_resonance_note(tmp_path):
    """docs/speed.md: beyond h Omega_max = pi, long many-mode runs can meet numerical resonances."""
    out = str(tmp_path / "run.csv")
    trig = ("--method", "trig", "--formulation", "inertial", "--stabilization", "none", "--no-plot", "--out", out)
    r = cli("--headless", "--modes", "64", "--dt", "0.5", "--t-end", "1", *trig)     # h Omega_max = 3.4 pi
    assert r.returncode == 0, r.stderr
    assert "note: h Omega_max = 3.42 pi" in r.stderr and "dt < pi / Omega_max = 0.146 s" in r.stderr
    r = cli("--headless", "--scene", "paper-fast", "--t-end", "1", "--no-plot", "--out", out)  # 0.06 pi
    assert r.returncode == 0 and "note" not in r.stderr, r.stderr


@pytest.mark.parametrize("option", ["--out", "--html"])
def test_an_unwritable_output_is_refused_before_the_run(tmp_path, option):
    """One line naming the option and the path, exit 2, before any step (nothing is run: no method line)."""
    bad = "/dev/null/run." + ("csv" if option == "--out" else "html")
    args = ["--headless", "--t-end", "1", "--out", str(tmp_path / "run.csv"), option, bad]
    r = cli(*args)
    assert r.returncode == 2 and r.stdout == "", r.stdout
    assert r.stderr.strip().splitlines() == [f"tricontact: error: {option} = {bad!r}: cannot be written: "
                                             "/dev/null is not a directory"]


def test_an_unwritable_sweep_directory_is_refused_before_any_point():
    r = cli("sweep", "--scene", "moving-load", "--grid", "drive.speed=1,2", "--metric", "max:w_mid",
            "--out", "/dev/null/study")
    assert r.returncode == 2 and r.stdout == ""
    assert r.stderr.strip().splitlines() == ["tricontact sweep: error: --out = '/dev/null/study': cannot be "
                                             "written: /dev/null is not a directory"]
