"""Method controls that cannot lie (GUI logic without a browser: handle values set from Python).

The dropdowns are checked as a set by the model's own validation; a refused choice is put back
to the running value with the reason under the dropdowns; a method brings the set it needs;
fixed-step methods show their step; the status line's first words say what the run is doing.
"""
import pytest

from tricontact.app.method_choice import MethodSet, compatible_set, keeps_constraints_itself, reference_stabilization
from tricontact.sim import load_scene

from .conftest import status_time, wait_until

pytestmark = pytest.mark.filterwarnings("ignore:plate.modes = .* of the same frequency")


#: The flexible cart in the deck's frame (the exact lumped model): the trigonometric methods refuse it.
DECK = {"cart.frame": "deck", "solver.formulation": "eliminated"}


def run_with(app, predicate, what):
    return wait_until(lambda: (s := app.runner.latest()).model is not None and predicate(s) and s, what=what)


@pytest.fixture
def app(make_app):
    a = make_app(grid=15)
    run_with(a, lambda s: s.run_id >= 1, "first run")
    return a


def test_the_model_judges_the_sets():
    paper = load_scene("paper")
    mine = MethodSet("dop853", "projection", "eliminated")
    assert compatible_set(paper, "trig4", mine)[0] == MethodSet("trig4", "none", "inertial")
    assert compatible_set(paper, "nullspace", mine)[0] == MethodSet("nullspace", "none", "eliminated")
    assert compatible_set(paper, "bdf", mine)[0].stabilization == "baumgarte"
    assert compatible_set(paper, "rk45", mine)[0] == MethodSet("rk45", "projection", "eliminated")
    assert compatible_set(load_scene("mt-truss"), "trig", mine)[0] == MethodSet("trig", "none", "inertial")
    assert compatible_set(load_scene("paper-planar"), "trig", mine)[0] == MethodSet("trig", "none", "inertial")
    assert compatible_set(load_scene("moving-load"), "trig", mine)[0] == MethodSet("trig", "none", "inertial")
    assert compatible_set(load_scene("paper-flexible-cart"), "trig", mine)[0] == MethodSet("trig", "none", "inertial")
    choice, why = compatible_set(load_scene("paper-flexible-cart", DECK), "trig", mine)
    assert choice is None and why.parameter == "cart.modes"         # trig needs the cart's mean axes
    fast = load_scene("paper-fast")
    assert reference_stabilization(fast) is None and keeps_constraints_itself(fast)
    unstab = load_scene("paper-unstabilised")
    assert reference_stabilization(unstab) == "energy" and not keeps_constraints_itself(unstab)


def test_picking_trig_brings_its_set_and_its_step(app):
    g = app.gui
    assert g.tol.visible and not g.dt.visible
    g.method.value = "trig4"
    assert (g.stabilization.value, g.formulation.value) == ("none", "inertial")
    assert g.dt.visible and not g.tol.visible
    snap = run_with(app, lambda s: s.model.scene.solver.method == "trig4" and s.t > 0.3, "trig4 running")
    assert snap.error is None and snap.reference is None and snap.keeps_constraints
    assert snap.model.scene.solver.dt == pytest.approx(g.dt.value)
    wait_until(lambda: "set for it" in g.method_note.content, what="the adjustment said")
    wait_until(lambda: "trig4, dt 0.01 s" in g.status.content and "tol" not in g.status.content.split("trig4")[1],
               what="the step, not a tolerance, in the status")
    g.dt.value = 0.05
    run_with(app, lambda s: s.model.scene.solver.dt == 0.05, "the new step")
    g.stabilization.value = "energy"                             # refused with trig4: put back, reason shown
    assert g.stabilization.value == "none"
    wait_until(lambda: "Stabilisation energy refused" in g.method_note.content
               and "solves the position and velocity" in g.method_note.content, what="the refusal's reason")
    assert app.runner.latest().model.scene.solver.stabilization == "none"
    g.method.value = "dop853"                                    # the user's own set comes back with it
    snap = run_with(app, lambda s: s.model.scene.solver.method == "dop853", "dop853 again")
    assert (snap.model.scene.solver.stabilization, snap.model.scene.solver.formulation) == ("projection", "eliminated")
    assert g.tol.visible and not g.dt.visible


def test_a_method_the_body_refuses_is_put_back_with_the_reason(make_app):
    app = make_app(load_scene("paper-flexible-cart", DECK), grid=15)
    run_with(app, lambda s: s.run_id >= 1, "first run")
    g = app.gui
    before = g.method.value
    g.method.value = "trig"
    assert g.method.value == before
    wait_until(lambda: "trig refused" in g.method_note.content and "cart.modes" in g.method_note.content,
               what="the reason under the dropdowns")
    assert app.runner.latest().model.scene.solver.method == before and app.runner.latest().error is None


def test_the_fast_preset_asks_for_nothing_it_already_has(app):
    g = app.gui
    g.preset.value = "paper-fast"
    snap = run_with(app, lambda s: s.spec.label == "paper-fast" and s.t > 0.3, "paper-fast running")
    assert (g.method.value, g.stabilization.value, g.formulation.value) == ("trig4", "none", "inertial")
    assert g.dt.visible and g.dt.value == 0.1
    assert snap.reference is None and "stabilis" not in snap.notice
    wait_until(lambda: "paper-fast:" in g.status.content, what="paper-fast status")
    text = g.status.content
    assert "no stabilised reference" not in text and "stabilization = none" not in text
    assert "no stabilisation needed" in text and "dt 0.1 s" in text and "tol" not in text.split("trig4")[1]


def test_the_status_line_says_playing_paused_or_stopped(app, make_app):
    g = app.gui
    wait_until(lambda: g.status.content.startswith("**playing**"), what="playing")
    g.play.value = True
    wait_until(lambda: g.status.content.startswith("**paused**"), what="paused")
    stopping = make_app(load_scene("paper", {"initial.cart_speed": 4.0}), grid=11, time_scale=20.0)
    wait_until(lambda: stopping.gui.status.content.startswith("**stopped (at t = ") and
               "left the plate" in stopping.gui.status.content.split("\n")[0], timeout=30, what="stopped (why)")
    assert status_time(stopping.gui.status.content) is not None


def test_the_status_says_what_auto_picked_with_its_settings(app):
    """The web UI's default (auto at the UI's accuracy, tricontact.app.run_request.web_ui_scene) runs trig4 on the
    paper scene; the status line names it with the step, stabilisation and formulation auto's plan set,
    not the scene's own (tol, projection, eliminated), which that run does not use."""
    wait_until(lambda: "paper" in app.gui.status.content and "(auto)" in app.gui.status.content, what="status")
    text = app.gui.status.content
    assert "trig4 (auto), dt 0.1 s, no stabilisation needed" in text and "inertial formulation" in text, text
    assert "projection" not in text and "eliminated" not in text, text
