"""Every shipped scene as a preset: it runs and draws; the drive's sliders; the energy balance of
scenes whose energy is not conserved (a moving base, a drive).

Each tolerance is a named constant with its reason.
"""
import numpy as np
import pytest

from tricontact.app.gui import DEFAULT_EXAGGERATION

from tricontact.app.painter import FIGURE_OF_BODY, MEMBER_PREFIX
from tricontact.app.plate_view import MeshGrid, ModalGrid, PlateGrid
from tricontact.app.run_request import RunRequest
from tricontact.app.sim_thread import SimThread, energy_balance
from tricontact.sim import BODIES, body_of, build_model, load_scene, run
from tricontact.sim.scenes.scene import available_scenes

from .conftest import app_threads, wait_until

#: The truss's view exaggeration (its registry entry): micrometre deflections.
TRUSS_EXAGGERATION = BODIES["truss"].exaggeration[0]

#: The app's work (tricontact.sim.observables.energy_balance.gauss_legendre per accepted step) against the runner's (per output interval,
#: tricontact.sim.observables.energy_balance.WorkSampler), relative to |W|: the same power on the same steps' dense output by the one
#: 4-node rule on two sets of pieces, each exact to far below the tol-1e-9 integration error
#: (measured 5e-13 for the rotating base after 1 s, 3e-13 for the drive after 2 s).
WORK_REL = 1e-10
#: E - E0 - W, relative to the run's energy scale max(|E0|, |E|, |W|): the conserved quantity of a
#: run with work sources, held to the paper scene's energy bound (1e-10, tests/physics/test_physics.py;
#: measured 2.5e-13 for the rotating base after 1 s, 4e-13 for the drive after 2 s).
BALANCE_REL = 1e-10


def _balance_ok(snap) -> bool:
    r = snap.readout
    scale = max(abs(snap.energy0), abs(r.get("energy_inertial", r["energy"])), abs(r["work"]))
    return abs(energy_balance(snap)) < BALANCE_REL * scale

#: Mode counts that split an equal-frequency pair warn (the status line says so too).
pytestmark = pytest.mark.filterwarnings("ignore:plate.modes = .* of the same frequency")


#: Seconds a preset may take to start and reach t = 0.3 s: moving-load's 100 modes, static start and first
#: steps took 3-15 s on a machine at load 5-9 (2 cores), under 2 s when idle; polled, not a pace.
PRESET_WAIT = 90.0


def _showing(app, label):
    """The snapshot once the run of preset ``label`` is past t = 0.3 s and the render loop has drawn it."""
    def ready():
        s = app.runner.latest()
        return (s.spec is not None and s.spec.label == label and s.t > 0.3 and s.readout
                and app.scene_writer._model is s.model and app.scene_writer.stats.frames > 0 and s)
    return wait_until(ready, timeout=PRESET_WAIT, what=f"preset {label} running and drawn")


def test_every_shipped_scene_runs_and_draws_finite_geometry(make_app):
    app = make_app(grid=15, time_scale=10.0)
    g = app.gui
    assert set(available_scenes()) <= set(g.preset.options)
    for label in available_scenes():
        g.preset.value = label
        snap = _showing(app, label)
        frames = app.scene_writer.stats.frames
        wait_until(lambda: app.scene_writer.stats.frames > frames + 1, what="two more frames")
        assert snap.error is None, (label, snap.error)
        assert app.scene_writer._error is None, (label, app.scene_writer._error)
        model, h = snap.model, app.scene_writer._scene
        expected = PlateGrid if hasattr(model.basis, "sine_tables") else ModalGrid
        assert isinstance(app.scene_writer._grid, expected), label
        painter = app.scene_writer.painter
        if body_of(model.scene).name in FIGURE_OF_BODY:             # the truss: its members, no surface mesh
            members = [node for key, node in painter.nodes.items() if key.startswith(MEMBER_PREFIX)]
            assert members and "plate" not in painter.nodes, label
            assert all(np.all(np.isfinite(node.points)) for node in members), label
        else:
            V, grid = h.plate.vertices, app.scene_writer._grid
            # a tool's mesh (paper-fe-mesh) is drawn on its own nodes, every other plate on the grid
            drawn = len(grid.mesh_reference) if isinstance(grid, MeshGrid) else len(grid.xs) * len(grid.ys)
            assert isinstance(grid, MeshGrid) == (getattr(model.basis, "surface_mesh", None) is not None), label
            assert len(V) == drawn and np.all(np.isfinite(V)), label
        assert np.all(np.isfinite(h.contacts.vertices)), label
        assert all(np.all(np.isfinite(part.vertices)) for part in h.cart_parts), label
        assert h.legs.visible == (model.cart is not None), label
        if model.cart is not None:
            assert np.all(np.isfinite(h.legs.points)) and len(h.legs.points) == len(model.cart.masses)
        assert g.drive_folder.visible == model.scene.drive.enabled, label
        wait_until(lambda: f"{label}:" in g.status.content, what=f"{label} status")
        text = g.status.content
        conservative = model.base is None and model.controller is None and not np.any(model.damping)
        assert ("energy drift" in text) == conservative and ("energy balance" in text) != conservative, label
        assert ("drive: s = " in text) == model.scene.drive.enabled, label


def test_drive_sliders_restart_the_run_with_their_values(make_app):
    app = make_app(load_scene("mt-truss"), grid=15)
    g, c = app.gui, app.controls
    assert g.drive_folder.visible
    wait_until(lambda: app.runner.latest().model is not None, what="first run")
    over = dict(c.current_spec().overrides)
    assert (over["drive.target"], over["drive.kp"], over["drive.kd"], over["drive.top_speed"]) == (25.0, 144.0, 648.0,
                                                                                                   0.025)
    assert "plate.youngs_modulus" not in over                        # unused by the truss
    g.stiffness.value = 1.0                                           # x10 on EI and GJ
    over = dict(c.current_spec().overrides)
    assert over["truss.bending_stiffness_z"] == pytest.approx(3.0e10) and over["truss.torsional_stiffness"] == \
        pytest.approx(1.5e9)
    for handle, key, value in ((g.target, "target", 30.0), (g.kp, "kp", 300.0), (g.kd, "kd", 900.0),
                               (g.top_speed, "top_speed", 0.05)):
        handle.value = value
        snap = wait_until(lambda: (s := app.runner.latest()).model is not None
                          and getattr(s.model.scene.drive, key) == value and s, what=f"drive.{key} = {value}")
        assert snap.error is None
    d = snap.model.scene.drive
    assert (d.target, d.kp, d.kd, d.top_speed) == (30.0, 300.0, 900.0, 0.05)
    assert snap.model.scene.truss.bending_stiffness_y == pytest.approx(4.0e10)
    assert g.other_mode.options[:2] == ("eta2 (y1)", "eta3 (t1)")    # the truss's modes, not (i,k)
    wait_until(lambda: "truss mid-length" in g.eta1_equivalent.content, what="eta1 readout")
    assert g.modes.label == "Truss modes"
    assert g.exaggeration.value == TRUSS_EXAGGERATION                 # micrometre deflections
    g.preset.value = "paper"
    assert not g.drive_folder.visible and g.exaggeration.value == DEFAULT_EXAGGERATION
    assert not any(k.startswith(("drive.", "truss.")) for k, _ in c.current_spec().overrides)
    g.preset.value = "mt-truss"                                       # back: the scene's own values
    assert g.drive_folder.visible and (g.target.value, g.kp.value) == (25.0, 144.0)
    assert g.exaggeration.value == TRUSS_EXAGGERATION


@pytest.fixture
def paused():
    made = []

    def make(spec):
        th = SimThread(spec, playing=False)
        made.append(th)
        th.start()
        wait_until(lambda: th.latest().run_id == 1, what="first run")
        return th

    yield make
    for th in made:
        assert th.stop()
    assert not app_threads()


def _stepped(th, n, t_end):
    for _ in range(n):
        th.post_step()
    return wait_until(lambda: (s := th.latest()).readout.get("t", -1.0) == pytest.approx(t_end, abs=1e-12) and s,
                      what=f"readout at t = {t_end}")


def test_moving_base_balance_and_work_agree_with_the_runner(paused):
    scene = load_scene("paper-rotating-base")
    th = paused(RunRequest(scene, label="paper-rotating-base"))
    snap = _stepped(th, 10, 1.0)                                      # dt_out = 0.1 s
    traj = run(build_model(scene), t_end=1.0, dt_out=0.1, accuracy=None)
    assert traj.t[-1] == pytest.approx(1.0)
    work = snap.readout["work"]
    assert abs(work) > 1e-3                                           # J: the base does work (2.2e-3 J by t = 1 s)
    assert abs(work - traj["base_work"][-1]) < WORK_REL * abs(work)
    assert _balance_ok(snap)
    assert snap.energy0 == pytest.approx(traj["energy_inertial"][0], rel=1e-12)


def test_drive_work_agrees_with_the_runner(paused):
    """The app's meter and the runner's external_work: one power (tricontact.sim.observables.energy_balance.external_power), one rule."""
    scene = load_scene("mt-truss", {"drive.t_start": 0.0})
    th = paused(RunRequest(scene, label="mt-truss"))
    snap = _stepped(th, 4, 2.0)                                       # dt_out = 0.5 s
    traj = run(build_model(scene), t_end=2.0, accuracy=None)
    work = snap.readout["work"]
    assert work > 1e-3                                                # J: the drive does work (1.1e-2 J by t = 2 s)
    assert abs(work - traj["external_work"][-1]) < WORK_REL * abs(work)
    assert _balance_ok(snap)


def test_a_buffer_stop_enters_the_app_balance(paused):
    """A heavy cart's stop at its end station (a plastic impact taking about 2000 J): the app's meter enters the
    stop's work as the drive's, and E - E0 - W stays closed after it."""
    scene = load_scene("moving-load", {"plate.modes": 15, "cart.mass": 1000.0, "initial.a1_x": 18.5,
                                       "output.after_arrival": 0.5})        # 2 m at 2 m/s: arrival at t = 1 s
    th = paused(RunRequest(scene, label="moving-load"))
    snap = _stepped(th, 30, 1.5)                                      # dt_out = 0.05 s
    assert snap.readout["work"] == pytest.approx(-0.5 * 1000.0 * 2.0 ** 2, rel=0.05)
    assert _balance_ok(snap)


def test_drive_balance(paused):
    scene = load_scene("mt-truss", {"drive.t_start": 0.0})
    th = paused(RunRequest(scene, label="mt-truss"))
    th.post_playing(True)
    snap = wait_until(lambda: (s := th.latest()).readout.get("t", 0.0) > 2.0 and s, what="readout past t = 2 s")
    r = snap.readout
    assert r["work"] > 0.5 * r["energy"] > 0                          # the drive does the work the MT gains
    assert _balance_ok(snap)
    assert r["s_target"] == pytest.approx(20.0 + 0.5 * 0.0025 * r["t"] ** 2, rel=1e-12)   # the trapezoid's ramp
    assert r["tracking_error"] == pytest.approx(r["s"] - r["s_target"], abs=1e-15)


#: The moving-load crossing's speed in these tests, m/s: the 20 m of rail in 2 s, so the crossing ends soon.
FAST_CROSSING = 10.0


def test_the_moving_load_preset_shows_what_runs_and_ends_its_crossing_cleanly(make_app):
    """A prescribed crossing's Drive folder holds its speed (no PD target, top speed or gains); the speed
    restarts the run at it, over the same stretch of rail; the crossing ends with "crossing done" (no
    error), pauses there or loops, and Play runs it again.  The UI runs fewer modes and says so."""
    from tricontact.app.run_request import CROSSING_TIME_SCALE, MAX_UI_MODES

    app = make_app(grid=15, time_scale=10.0)
    g = app.gui
    g.preset.value = "moving-load"
    assert g.drive_folder.visible and g.speed.visible and g.end_action.visible
    assert not (g.target.visible or g.top_speed.visible or g.kp.visible or g.kd.visible)
    assert g.speed.value == 2.0 and g.time_scale.value == "1x" and CROSSING_TIME_SCALE == 1.0
    assert g.modes.value <= MAX_UI_MODES
    snap = _showing(app, "moving-load")
    assert snap.model.n_modes == g.modes.value < load_scene("moving-load").plate.modes
    wait_until(lambda: "prescribed crossing at 2 m/s" in g.status.content and "of the scene's 100 modes"
               in g.status.content, what="the crossing's words and the mode note")
    assert "kp" not in g.status.content
    g.time_scale.value = "10x"
    g.speed.value = FAST_CROSSING
    snap = wait_until(lambda: (s := app.runner.latest()).model is not None and s.model.scene.drive.speed ==
                      FAST_CROSSING and s, timeout=PRESET_WAIT, what="the run at the new speed")
    scene = snap.model.scene
    assert scene.drive.end_station == 20.5 and "prescribed crossing at 10 m/s" in \
        wait_until(lambda: "at 10 m/s" in g.status.content and g.status.content, what="the new speed's words")
    done = wait_until(lambda: (s := app.runner.latest()).finished and s, timeout=PRESET_WAIT, what="crossing done")
    assert done.finished == "crossing done" and done.stopped is None and not done.halted and done.error is None
    assert done.t == pytest.approx(2.0, abs=1e-9)
    wait_until(lambda: "**crossing done**" in g.status.content, what="the status's clean end")
    assert "press Reset" not in g.status.content
    run_id = done.run_id
    g.play.value = True                                  # Play after the end: the crossing again
    wait_until(lambda: (s := app.runner.latest()).run_id > run_id and not s.finished, what="the crossing again")
    g.end_action.value = "loop"
    first = wait_until(lambda: (s := app.runner.latest()).finished and s, timeout=PRESET_WAIT, what="second end")
    wait_until(lambda: app.runner.latest().run_id > first.run_id, timeout=PRESET_WAIT, what="the loop's restart")
    g.preset.value = "paper"                             # a preset of no time scale of its own: the one before
    assert g.time_scale.value == "10x" and not g.drive_folder.visible


#: A short trapezoid move on mt-truss, so that it arrives within seconds: its length (m), speed and acceleration.
SHORT_MOVE_LENGTH = 0.5
SHORT_MOVE = {"drive.top_speed": 0.1, "drive.acceleration": 0.05}


def test_a_trapezoid_travel_ends_cleanly_where_its_scene_ends_on_arrival(make_app):
    """A prescribed trapezoid-profile move (mt-truss's travel as a constraint) in a scene that ends on its arrival
    (``output.end = "arrival"``) ends in the UI with "crossing done" when its reference comes to rest at the
    target, at the headless run's planned end (a short move, so that it arrives soon)."""
    from tricontact.app.cli import web_ui_scene
    from tricontact.sim import planned_end

    base = load_scene("mt-truss")
    scene = web_ui_scene(base.replace(**{"drive.mode": "prescribed", "output.end": "arrival", **SHORT_MOVE,
                                         "drive.target": base.initial.a1_x + SHORT_MOVE_LENGTH}))
    end = planned_end(scene)
    assert end.kind == "arrival" and np.isfinite(end.t)
    app = make_app(scene, grid=15, time_scale=100.0)
    done = wait_until(lambda: (s := app.runner.latest()).finished and s, timeout=PRESET_WAIT, what="crossing done")
    assert done.finished == "crossing done" and done.stopped is None and done.error is None
    assert done.t == pytest.approx(end.t, abs=1e-9)
    wait_until(lambda: "**crossing done**" in app.gui.status.content, what="the status's clean end")
