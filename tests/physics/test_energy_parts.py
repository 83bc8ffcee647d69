"""The energy split into parts (tricontact.sim.observables.energy_parts): the parts are the energy, and they
move as the physics says.

Each tolerance is a named constant with its reason.
"""
import math

import numpy as np
import pytest

from tricontact.sim import Simulation, build_model, energy_parts, load_scene, mode_energies
from tricontact.sim.dynamics.eliminated import energy

#: The parts are the terms of ``energy``'s own sum, regrouped (the cart's translation and rotation added
#: first): only the rounding of a sum of four to six terms differs, a few ulps of the total (measured
#: 3e-16 relative on these scenes); 1e-14 leaves room for longer dot products at more modes.
PARTS_SUM_RTOL = 1e-14
#: The same in joules where the energy is near zero (mt-truss starts at rest): rounding of ~1 J terms.
PARTS_SUM_ATOL = 1e-14
#: Simulated time over which states are drawn for the sum checks, s, and how many.
SPAN, SAMPLES = 10.0, 6
#: A light cart: the moving-load scene's 10 g on the paper's 17.3 t plate.
LIGHT_CART_MASS = 0.01
#: The cart's effect on the plate's modes is first order in its mass ratio m / M_plate: the free
#: oscillator's closed form holds to (this factor) x m / M_plate of E0 (measured 11 m / M at 10 g and at
#: 0.1 g, linear in m); 100 leaves an order of magnitude.
LIGHT_CART_FACTOR = 100.0
#: Cart masses a hundred times apart change that deviation a hundred times (first order in m): the
#: measured ratio is 97; this band admits the next order's share at 10 g and rounding at 0.1 g.
FIRST_ORDER_BAND = (50.0, 200.0)


def _states(scene, span=SPAN, samples=SAMPLES):
    """(model, [(t, approach-1 state)]) of a run of ``scene`` at ``samples`` times over ``span`` s."""
    model = build_model(scene)
    sim = Simulation(model)
    out = [(t, sim.formulation.to_eliminated(model, y)) for t, y in sim.states_at(np.linspace(0.0, span, samples))]
    assert len(out) == samples, sim.stopped
    return model, out


@pytest.mark.parametrize("name, overrides", [
    ("paper", {}),                                  # the analytic plate, rigid cart (the fast path)
    ("paper", {"plate.basis": "fe"}),               # the FE plate (staged path)
    ("mt-truss", {}),                               # the truss, driven and damped
    ("paper-flexible-cart", {"cart.frame": "deck", "solver.formulation": "eliminated"}),   # leg modes, lumped masses
])
def test_the_parts_sum_to_the_energy_channel(name, overrides):
    model, states = _states(load_scene(name, overrides) if overrides else load_scene(name))
    for t, state in states:
        parts = energy_parts(model, state)
        total = parts["plate_kinetic"] + parts["plate_strain"] + parts["cart_kinetic"] + parts["cart_strain"]
        e = energy(model, state)
        assert total == pytest.approx(e, rel=PARTS_SUM_RTOL, abs=PARTS_SUM_ATOL), (t, parts)
        assert parts["cart_kinetic"] == pytest.approx(parts["cart_translational"] + parts["cart_rotational"],
                                                      rel=PARTS_SUM_RTOL, abs=PARTS_SUM_ATOL)
        assert min(parts.values()) >= 0.0, parts                   # kinetic and strain energies
        assert mode_energies(model, state).sum() == pytest.approx(parts["plate_kinetic"] + parts["plate_strain"],
                                                                  rel=PARTS_SUM_RTOL, abs=PARTS_SUM_ATOL)
        if model.cart is None:
            assert parts["cart_strain"] == 0.0


def test_the_paper_start_is_all_plate_strain():
    """At rest in mode 1 (eta1 = -20 sqrt(kg) m): V_plate = 1/2 Omega_11^2 eta1^2 (README: 45.5068 J), no kinetic energy."""
    model, [(_, state)] = _states(load_scene("paper"), 0.0, 1)
    parts = energy_parts(model, state)
    assert parts["plate_strain"] == pytest.approx(0.5 * model.omega2[0] * 20.0**2, rel=PARTS_SUM_RTOL)
    assert parts["plate_kinetic"] == 0.0 and parts["cart_kinetic"] == 0.0


def _free_oscillator_deviation(cart_mass: float) -> tuple[float, float]:
    """Largest |V_plate - E0 cos^2(Omega t)| and |T_plate - E0 sin^2(Omega t)| over 20 s of the paper scene
    with a cart of ``cart_mass`` kg (inertia ``cart_mass`` kg m^2), relative to E0; and m / M_plate."""
    scene = load_scene("paper", {"cart.mass": cart_mass, "cart.inertia": [cart_mass] * 3})
    model, states = _states(scene, 20.0, 41)
    omega = math.sqrt(model.omega2[0])
    e0 = energy_parts(model, states[0][1])["plate_strain"]
    worst = 0.0
    for t, state in states:
        p = energy_parts(model, state)
        worst = max(worst, abs(p["plate_strain"] - e0 * math.cos(omega * t) ** 2),
                    abs(p["plate_kinetic"] - e0 * math.sin(omega * t) ** 2))
    plate = scene.plate
    return worst / e0, cart_mass / (plate.density * plate.thickness * plate.length_x * plate.length_y)


def test_a_light_cart_leaves_the_plate_a_free_oscillator():
    """With a cart much lighter than the plate, mode 1 started at rest oscillates freely,
    eta1 = eta1(0) cos(Omega t): the plate's strain energy is E0 cos^2(Omega t) and its kinetic
    energy E0 sin^2(Omega t), up to the first order in the mass ratio (which shrinks with the cart)."""
    light, ratio = _free_oscillator_deviation(LIGHT_CART_MASS)
    assert light < LIGHT_CART_FACTOR * ratio, (light, ratio)
    lighter, _ = _free_oscillator_deviation(LIGHT_CART_MASS / 100.0)
    assert FIRST_ORDER_BAND[0] < light / lighter < FIRST_ORDER_BAND[1], (light, lighter)
