"""The output rows of trig runs (:mod:`tricontact.sim.observables.channel_blocks`, one evaluation of K inertial
states for every body, drive, load and moving base) held to the hinge chain's rows of the same states
(:func:`tricontact.sim.observables.channels.outputs` of ``TrigInertial.to_eliminated``): two formulations of the
contact forces, the drive's force, the damping, the loads and the base's power agreeing at every channel, on the
analytic plate's sine tables, an FE plate's and the truss's own point evaluation, the rails and planar contact."""
import numpy as np
import pytest

from tricontact.sim import build_model, load_scene
from tricontact.sim.integrators.formulations import Formulation
from tricontact.sim.integrators.trig import TrigInertial
from tricontact.sim.observables import channel_blocks as cb
from tricontact.sim.observables.channels import channel_names, outputs as outputs_eliminated, row
from tricontact.sim.runner import Simulation

from .test_trig_loads import LOADED, MOVING_LOAD

#: Every channel against the hinge chain's, relative to the channel's largest |value| over the states: both
#: solve the same equations at the same state in other coordinates (measured 1.1e-13 on fC_x, 1e-15 elsewhere).
ROW_MATCH = 1e-9
#: The residual (max |Phi|, m) against the hinge chain's: both evaluate the feet against the body's points at
#: the stored xi; its value is ~1e-11 m, so it is compared in metres (measured 2.2e-16 m).
RESIDUAL_MATCH = 1e-13
#: The same block computed whole and split into blocks, or one state at a time: the same arithmetic per state.
SPLIT_MATCH = 1e-14
#: trig4 at a step of 0.05 s.
TRIG = dict(method="trig4", dt=0.05, formulation="inertial", stabilization="none")
#: A 5 cm move from 1 s: the triangular profile (0.0025 m/s^2) reaches 1.1 cm/s at 5.5 s and stops at 10 s.
SHORT_MOVE = {"drive.target": 20.05, "drive.t_start": 1.0}
#: States before (t < 1 s), during and after (t > 10 s) the move, s; between step ends as well as on them.
TIMES = np.array([0.5, 1.0, 2.3, 5.5, 7.33, 10.0, 10.5, 13.0])


@pytest.fixture(scope="module")
def driven():
    """The driven, damped truss (mt-truss with :data:`SHORT_MOVE`), its formulation and states at :data:`TIMES`."""
    model = build_model(load_scene("mt-truss", SHORT_MOVE))
    sim = Simulation(model, 14.0, **TRIG)
    ts, ys = zip(*sim.states_at(TIMES))
    return model, sim.formulation, np.array(ts), np.array(ys)


def rows_against_the_hinge_chain(model, f, ts, ys) -> dict:
    """Assert that every channel of ``f.output_rows`` at the states ``ys`` (at ``ts``) is the hinge chain's;
    return the hinge chain's columns by name."""
    assert isinstance(f, TrigInertial)
    fast = f.output_rows(model, ts, ys)
    chain = np.array([row(model, t, outputs_eliminated(model, f.to_eliminated(model, y), t)) for t, y in zip(ts, ys)])
    names = channel_names(model)
    assert fast.shape == chain.shape == (len(ts), len(names))
    for j, name in enumerate(names):
        if name in ("external_work", "base_work"):   # the runner's, nan in both
            assert np.isnan(fast[:, j]).all() and np.isnan(chain[:, j]).all()
        elif name == "residual":
            assert np.abs(fast[:, j] - chain[:, j]).max() <= RESIDUAL_MATCH
        else:
            scale = np.abs(chain[:, j]).max()
            assert np.abs(fast[:, j] - chain[:, j]).max() <= ROW_MATCH * scale, name
    return {n: chain[:, j] for j, n in enumerate(names)}


def test_the_driven_rows_are_the_hinge_chains(driven):
    """Every channel (pose, modes, energy, contact forces and their normal parts, the drive's columns) of the
    inertial evaluation with the drive's generalised force and the damping in Q1, at states before, during and
    after the move, against the hinge chain's equations of motion at the same states."""
    col = rows_against_the_hinge_chain(*driven)
    ts = driven[2]
    moving = (ts > 1.0) & (ts < 10.0)
    assert np.abs(col["drive_force"][moving]).min() > 0.1          # the drive acts during the move ...
    assert np.abs(col["s_dot"][moving]).min() > 1e-3               # ... and the MT travels
    assert col["damping_power"].max() > 0                           # the damping dissipates


def test_one_state_and_split_blocks_give_the_blocks_rows(driven, monkeypatch):
    """``TrigInertial.outputs`` (one state, as a dict) and a block split into pieces give the same rows as the
    whole block."""
    model, f, ts, ys = driven
    whole = f.output_rows(model, ts, ys)
    single = np.array([row(model, t, f.outputs(model, y, t)) for t, y in zip(ts, ys)])
    monkeypatch.setattr(cb, "BLOCK_ELEMENTS", 9 * model.n_modes * 3)     # blocks of three states
    split = cb.channel_rows(model, ts, ys)
    for other in (single, split):
        assert np.allclose(other, whole, rtol=SPLIT_MATCH, atol=SPLIT_MATCH, equal_nan=True)


@pytest.mark.parametrize("scene, overrides, t_end", [("paper", LOADED, 20.0), ("moving-load", MOVING_LOAD, 10.0)],
                         ids=["loaded-paper", "moving-load"])
def test_the_rows_of_a_prescribed_drive_under_loads_are_the_hinge_chains(scene, overrides, t_end):
    """A prescribed travel (its row in the saddle-point system, its multiplier the drive's force) and the loads
    (on the cart and the plate's self-weight): every channel against the hinge chain's, before, during and
    after the move of the loaded paper scene, and along moving-load's constant-speed travel; and the power terms
    (the drive's multiplier on s_dot, the load's force on the velocities) as the hinge chain's."""
    model = build_model(load_scene(scene, overrides))
    sim = Simulation(model, t_end, **TRIG)
    ts, ys = map(np.array, zip(*sim.states_at(np.array([0.0, 1.0, 2.3, 5.5, 7.33, 9.5]))))
    f = sim.formulation
    col = rows_against_the_hinge_chain(model, f, ts, ys)
    fast = np.array([f.power_terms(model, y, t) for t, y in zip(ts, ys)])        # the powers, as the app's meter
    chain = np.array([Formulation.power_terms(f, model, y, t) for t, y in zip(ts, ys)])   # takes them
    assert np.abs(fast - chain).max() <= ROW_MATCH * np.abs(chain).max()
    moving = (ts > 2.0) & (ts < 9.9)
    assert np.abs(col["drive_force"][moving]).max() > 1e-3           # the drive acts (moving-load's light cart:
    assert np.abs(col["s_dot"][moving]).min() > 0.01                 # ~0.01 N) ... and the cart travels


#: A PD drive from rest to x = 14 m on a scene without one (5 cm/s, 2.5 cm/s^2).
PD_MOVE = {"drive.enabled": True, "drive.kp": 20.0, "drive.kd": 50.0, "drive.target": 14.0, "drive.top_speed": 0.05,
           "drive.acceleration": 0.025}
#: A moving cart over a vibrating plate of 64 modes.
MOVING_64 = {"plate.modes": 64, "initial.cart_speed": 0.3, "initial.eta_dot2": 3.0}
#: A prescribed travel at 0.1 m/s to x = 15 m.
PRESCRIBED_MOVE = {"drive.enabled": True, "drive.mode": "prescribed", "drive.profile": "constant", "drive.speed": 0.1,
                   "drive.end_station": 15.0}


@pytest.mark.parametrize("scene, overrides", [
    ("paper", {}), ("paper", MOVING_64), ("paper-fe-mesh", PD_MOVE), ("paper-planar", {"load.gravity": [0.0, 0.0, -1.0]}),
    ("paper-rotating-base", {}), ("paper-rotating-base", PD_MOVE), ("paper-rotating-base", PRESCRIBED_MOVE)],
    ids=["sines", "sines-64-modes", "fe-plate-pd-drive", "planar-gravity", "moving-base", "moving-base-pd-drive",
         "moving-base-prescribed"])
def test_the_rows_of_every_kind_of_scene_are_the_hinge_chains(scene, overrides):
    """Every channel of the one evaluation against the hinge chain's at states on and between step ends: the
    analytic plate's sine tables, an FE plate's point evaluation with a PD drive, planar contact (six contact
    coordinates) under gravity, a moving base alone and with a PD or a prescribed drive (the base's power from
    every force of the body on the cart, the drive's too); and the power terms as the hinge chain's."""
    model = build_model(load_scene(scene, overrides))
    sim = Simulation(model, 6.0, **TRIG)
    ts, ys = map(np.array, zip(*sim.states_at(np.array([0.0, 0.5, 1.23, 3.0, 4.71]))))
    f = sim.formulation
    col = rows_against_the_hinge_chain(model, f, ts, ys)
    fast = f.power_rows(model, ts, ys)
    chain = np.array([Formulation.power_terms(f, model, y, t) for t, y in zip(ts, ys)])
    assert np.abs(fast - chain).max() <= ROW_MATCH * max(np.abs(chain).max(), 1.0)
    assert np.abs(col["fC_z"]).max() > 0.0                                  # the contacts carry force
    if "drive.enabled" in overrides:
        assert np.abs(col["drive_force"][1:]).max() > 1e-3                  # the drive acts
    if model.base is not None:
        assert np.abs(col["base_power"]).max() > 1e-6                       # the base does work
