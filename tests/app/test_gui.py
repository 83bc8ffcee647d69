"""GUI logic without a browser: set handle values from Python, check restarts and parameters."""
import time

import numpy as np

import pytest

from tricontact.app.run_request import UNSTABILISED_PRESET
from tricontact.sim import load_scene

from .conftest import status_time, wait_until

#: Mode counts that split an equal-frequency pair warn (the status line says so too).
pytestmark = pytest.mark.filterwarnings("ignore:plate.modes = .* of the same frequency")


def run_with(app, predicate, what):
    return wait_until(lambda: (s := app.runner.latest()).model is not None and predicate(s) and s, what=what)


@pytest.fixture
def app(make_app):
    a = make_app(grid=21)
    run_with(a, lambda s: s.run_id >= 1, "first run")
    return a


def test_default_first_look(app):
    g = app.gui
    assert g.time_scale.value == "5x"                                     # several times real time
    assert app.runner.latest().time_scale == 5.0
    assert g.exaggeration.value == 10.0 and g.show_trace.value and g.show_forces.value
    assert app.host == "127.0.0.1"
    wait_until(lambda: status_time(g.status.content) is not None, what="status line")
    assert "real-time factor" in g.status.content and "energy drift" in g.status.content
    assert "residual" in g.status.content and "contact forces" in g.status.content
    assert "cart mass 100 kg" in g.status.content
    assert "-304 mm" in g.eta1_equivalent.content           # eta1 = -20 as the midpoint deflection
    assert g.status.content.startswith("**playing**")


def test_model_sliders_restart_with_the_new_values(app):
    g = app.gui
    run_with(app, lambda s: s.t > 2.0, "t > 2 s")
    g.mass.value = 50.0
    snap = run_with(app, lambda s: s.model.mass == 50.0, "restart with mass 50")
    assert snap.t < 1.5
    wait_until(lambda: "cart mass 50 kg" in g.status.content, what="status shows mass 50")
    g.stiffness.value = 1.0
    snap = run_with(app, lambda s: s.model.scene.plate.youngs_modulus == pytest.approx(6.9e11), "stiffer plate")
    assert snap.model.mass == 50.0
    g.eta1.value = -10.0
    snap = run_with(app, lambda s: s.model.scene.initial.eta[1] == -10.0, "new eta1")
    wait_until(lambda: "-152 mm" in g.eta1_equivalent.content, what="eta1 equivalent")


def test_rapid_changes_coalesce(app):
    g = app.gui
    first = app.runner.latest().run_id
    for m in range(200, 260):
        g.mass.value = float(m)
    snap = run_with(app, lambda s: s.model.mass == 259.0, "newest mass")
    assert snap.run_id - first < 60             # not one run per slider value


def test_modes_and_other_mode_amplitudes(app):
    g = app.gui
    g.modes.value = 8
    snap = run_with(app, lambda s: s.model.n_modes == 8, "8 modes")
    assert len(g.other_mode.options) == 7 and g.other_mode.options[0].startswith("eta2 (")
    g.other_mode.value = g.other_mode.options[2]                # eta4
    assert g.other_amplitude.value == 0.0
    g.other_amplitude.value = 5.0
    snap = run_with(app, lambda s: s.model.scene.initial.eta.get(4) == 5.0, "eta4 = 5")
    g.other_mode.value = g.other_mode.options[0]
    assert g.other_amplitude.value == 0.0                        # shows eta2's value
    g.other_mode.value = g.other_mode.options[2]
    assert g.other_amplitude.value == 5.0
    g.modes.value = 2                                            # eta4 is dropped, not an error
    snap = run_with(app, lambda s: s.model.n_modes == 2, "2 modes")
    assert 4 not in snap.model.scene.initial.eta and snap.error is None
    assert "drop mode (1,2)" in snap.notice                      # (2,1) kept, (1,2) dropped


def test_buttons_pause_step_and_reset(app):
    g = app.gui
    run_with(app, lambda s: s.t > 1.0, "t > 1 s")
    g.play.value = True                                          # a click
    snap = run_with(app, lambda s: not s.playing, "paused")
    time.sleep(0.3)
    t_paused = app.runner.latest().t
    time.sleep(0.3)
    assert app.runner.latest().t == t_paused
    g.step.value = True
    run_with(app, lambda s: s.t == pytest.approx(t_paused + 0.1), "one step of dt_out")
    run_id = app.runner.latest().run_id
    g.reset.value = True
    snap = run_with(app, lambda s: s.run_id == run_id + 1, "reset")
    assert snap.t == 0.0 and not snap.playing
    g.play.value = True
    run_with(app, lambda s: s.playing and s.t > 0.5, "playing again")


def test_time_scale_reads_as_a_factor(app):
    assert "5x" in app.gui.time_scale.options and "0.1x" in app.gui.time_scale.options
    app.gui.time_scale.value = "1x"
    run_with(app, lambda s: s.time_scale == pytest.approx(1.0), "1x")
    app.gui.time_scale.value = "100x"
    run_with(app, lambda s: s.time_scale == pytest.approx(100.0), "100x")
    wait_until(lambda: "requested 100x" in app.gui.status.content, what="the status says 100x")


def test_presets_include_a_failing_method_beside_a_stabilised_reference(app):
    g = app.gui
    g.mass.value = 70.0
    run_with(app, lambda s: s.model.mass == 70.0, "mass 70")
    failing = [o for o in g.preset.options if o == UNSTABILISED_PRESET or "unstabilised" in o]
    assert failing, g.preset.options
    g.preset.value = failing[0]
    snap = run_with(app, lambda s: s.spec.label == failing[0] and s.reference is not None, "failing preset")
    assert g.mass.value == 100.0 and g.stabilization.value == "none"          # the preset's values
    assert snap.model.scene.solver.stabilization == "none" and snap.model.scene.solver.method == "rk45"
    wait_until(lambda: "stabilised reference" in g.status.content and "no stabilisation" in g.status.content,
               what="both runs' numbers in the status")
    g.preset.value = g.preset.options[0]
    snap = run_with(app, lambda s: s.spec.label == g.preset.options[0] and s.reference is None,
                    "back to the start preset")
    assert snap.model.scene.solver.stabilization == "projection"


def test_method_dropdowns_restart_and_bad_combinations_show_the_message(app):
    g = app.gui
    g.formulation.value = "augmented"
    snap = run_with(app, lambda s: s.model.scene.solver.formulation == "augmented" and s.t > 0.5, "augmented")
    assert snap.readout and snap.points.shape == (4, 3)
    g.formulation.value = "eliminated"
    g.method.value = "rk4"                                       # fixed step: the app supplies a dt
    snap = run_with(app, lambda s: s.model.scene.solver.method == "rk4", "rk4")
    assert snap.model.scene.solver.dt > 0
    g.method.value = "bdf"                     # multistep: projection refused, baumgarte brought with it
    assert g.stabilization.value == "baumgarte"
    run_with(app, lambda s: s.model.scene.solver.method == "bdf", "bdf")
    g.stabilization.value = "projection"                         # refused with bdf: put back, reason shown
    assert g.stabilization.value == "baumgarte"
    wait_until(lambda: "multistep" in g.method_note.content and "refused" in g.method_note.content,
               what="the model's message under the dropdowns")
    assert app.runner.latest().model.scene.solver.method == "bdf" and app.runner.alive
    g.method.value = "dop853"                  # the user's own projection comes back with it
    snap = run_with(app, lambda s: s.model.scene.solver.method == "dop853" and s.error is None, "dop853 again")
    assert snap.model.scene.solver.stabilization == "projection" and g.stabilization.value == "projection"


def test_an_invalid_combination_shows_the_models_message(app):
    spec = app.controls.current_spec().with_overrides({"initial.a1_x": 30.0})
    app.runner.post_restart(spec)
    wait_until(lambda: "initial.a1_x" in app.gui.status.content and "error" in app.gui.status.content,
               what="error in the status")
    assert app.scene_writer.alive and app.runner.alive


def test_start_scene_from_the_command_line_is_the_first_preset(make_app):
    a = make_app(load_scene("paper", {"cart.mass": 42.0}), grid=11)
    assert a.gui.preset.value == "paper (command line)" and a.gui.mass.value == 42.0
    run_with(a, lambda s: s.model.mass == 42.0, "mass 42")


@pytest.mark.timing
def test_render_loop_publishes_frames_and_measures_restart_latency(app):
    frames = app.scene_writer.stats.frames
    time.sleep(0.5)
    assert app.scene_writer.stats.frames - frames >= 5
    n = len(app.scene_writer.stats.restart_latencies)
    app.gui.mass.value = 123.0
    wait_until(lambda: len(app.scene_writer.stats.restart_latencies) > n, what="restart latency")
    assert 0 < app.scene_writer.stats.restart_latencies[-1] < 2.0
    v = app.scene_writer._scene.plate.vertices.copy()
    time.sleep(0.4)
    assert (app.scene_writer._scene.plate.vertices != v).any()          # the plate moves


def test_the_panel_for_a_room(app):
    """The play button says what a press does; the jargon sits behind a closed Advanced fold; the cart
    close-up frames the cart from a few of its spans."""
    from tricontact.app.gui import ADVANCED_FOLDER, CAMERA_VIEWS, PAUSE_TEXT, PLAY_TEXT
    from tricontact.app.scene_writer import camera_view, cart_span

    g = app.gui
    wait_until(lambda: g.play.label == PAUSE_TEXT, what="'Pause' while it plays")
    g.play.value = True
    wait_until(lambda: g.play.label == PLAY_TEXT, what="'Play' once paused")
    g.play.value = True
    wait_until(lambda: g.play.label == PAUSE_TEXT, what="'Pause' again")
    assert g.advanced.label == ADVANCED_FOLDER and not g.advanced.expand_by_default
    scene = app.runner.latest().model.scene
    cart = np.array([10.0, 17.0, 0.0])
    assert "Cart close-up" in CAMERA_VIEWS
    position, look_at = camera_view("Cart close-up", 25.0, 25.0, (15.0, 19.0), cart, cart_span(scene))
    distance = np.linalg.norm(np.array(position) - cart)
    assert np.allclose(look_at, cart) and cart_span(scene) < distance < 3 * cart_span(scene)
    far, _ = camera_view("Overview", 25.0, 25.0, (15.0, 19.0), cart)
    assert distance < 0.5 * np.linalg.norm(np.array(far) - cart)


def test_the_unstabilised_preset_draws_the_reference_cart_beside_the_failing_one(app):
    """The failing method's preset runs a stabilised reference beside it: its cart is drawn translucent,
    apart from the failing one once the drift shows, and hidden again on a stabilised preset."""
    g, writer = app.gui, app.scene_writer
    g.preset.value = "paper-unstabilised"
    snap = run_with(app, lambda s: s.spec.label == "paper-unstabilised" and s.reference_pose is not None
                    and s.t > 2.0, "the reference beside the failing run")
    ghosts = wait_until(lambda: writer.painter.ghost_nodes and all(h.visible for h in writer.painter.ghost_nodes)
                        and writer.painter.ghost_nodes, what="the ghost cart drawn")
    assert len(ghosts) == len(writer.painter.cart_nodes) and all(h.opacity < 1 for h in ghosts)
    assert "translucent cart" in wait_until(lambda: "stabilised reference" in g.status.content and g.status.content,
                                            what="the reference's line")
    g.preset.value = "paper"
    run_with(app, lambda s: s.spec.label == "paper" and s.reference_pose is None, "a stabilised run")
    wait_until(lambda: not any(h.visible for h in writer.painter.ghost_nodes), what="the ghost hidden")
