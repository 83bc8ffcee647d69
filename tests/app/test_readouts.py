"""Legible readouts without a browser: SI prefixes, 3 significant digits, the body's own words, units of the sliders.

Each tolerance is a named constant with its reason.
"""
import math

import numpy as np
import pytest

from tricontact.app.gui import modes_label, time_scale_options, time_scale_text
from tricontact.app.readouts import (chart_series, eta1_equivalent_text, forces_text, method_text, state_words,
                                     stiffness_text, w_mid_title)
from tricontact.app.sim_thread import Snapshot
from tricontact.app.units import nice_125, prefix_for, si, si_vector
from tricontact.sim import load_scene

#: Scaled chart values against the SI values times the prefix's factor: one product, rounding only.
SCALE_RTOL = 1e-15
#: A curve drawn less its offset, in its unit (µm here): 12 m + w holds w only to 12 m's rounding (2.7e-15 m,
#: 2.7e-9 µm).
OFFSET_ATOL = 1e-8


def test_si_prefixes_and_significant_digits():
    assert si(-0.00412, "N") == "-4.12 mN"
    assert si(0.30412, "m") == "304 mm"
    assert si(1.234e-6, "m") == "1.23 µm"
    assert si(999.6, "N") == "1.00 kN"                 # the rounding carries into the next prefix
    assert si(0.0, "N") == "0 N" and si(-0.0, "N") == "0 N" and si(math.nan, "N") == "n/a"
    assert si(6.9e10, "Pa") == "69.0 GPa"
    assert prefix_for(3.2e-6) == ("µ", 1e6) and prefix_for(0.0) == ("", 1.0)


def test_a_force_vector_has_one_prefix_and_never_reads_minus_zero():
    assert si_vector([0.0012, -3e-7, 0.00456], "N") == "(1.20, 0.00, 4.56) mN"
    text = forces_text({f"f{p}_{c}": v for p in "ABC" for c, v in zip("xyz", (1e-4, -2e-6, -3e-3))})
    assert text.startswith("A (0.10, 0.00, -3.00) mN")               # 3 digits for the largest component
    assert "-0.00 " not in si_vector([-1e-9, 1.0, 2.0], "N")


def test_1_2_5_rounding():
    assert [nice_125(x) for x in (0.3, 3.1, 7.0, 10.0)] == [0.5, 5.0, 10.0, 10.0]
    assert nice_125(0.3, up=False) == 0.2


def test_a_micrometre_chart_is_drawn_in_micrometres_with_the_unit_in_its_label():
    t = np.arange(5) * 0.1
    w = np.array([0.0, 1.0e-6, -2.5e-6, 3.0e-6, 0.5e-6])          # the truss's w_mid, m
    truss = load_scene("mt-truss")
    (x, y, top, bottom), series, title, bands = chart_series({"t": t, "w_mid": w}, "w_mid", truss, cursor=3)
    assert series[1]["label"] == "w_mid (µm)" and title == "w_mid: truss mid-length deflection (µm)"
    np.testing.assert_allclose(y, w * 1e6, rtol=SCALE_RTOL)
    # the instant shown: a bar from the curve's minimum to its maximum around the cursor, the curve elsewhere
    assert top[3] == y.max() and bottom[3] == y.min() and top[0] == y[0] and bottom[0] == y[0]
    assert bands == ({"series": (2, 1), "fill": bands[0]["fill"]}, {"series": (1, 3), "fill": bands[1]["fill"]})
    assert np.isfinite(top).all() and np.isfinite(bottom).all()   # no nan: it stops viser's chart updates
    # a chart keeps its unit while the values read well in it
    _, series, _, _ = chart_series({"t": t, "w_mid": w * 1e2}, "w_mid", truss, keep="µm")   # 300 µm
    assert series[1]["label"] == "w_mid (µm)"
    _, series, _, _ = chart_series({"t": t, "w_mid": w * 1e5}, "w_mid", truss, keep="µm")
    assert series[1]["label"] == "w_mid (mm)"
    (_, y, _, _), series, title, _ = chart_series({"t": t, "X": 12.0 + w}, "X", truss)
    assert series[1]["label"] == "X − 12 m (µm)" and title.endswith("− 12 m (µm)")   # a round offset, then µm
    np.testing.assert_allclose(y, w * 1e6, rtol=0, atol=OFFSET_ATOL)
    (_, y, _, _), series, _, _ = chart_series({"t": t, "X": 4.0 * t}, "X", truss)      # a travel: no offset
    assert series[1]["label"] == "X (m)"
    (_, y, _, _), series, _, _ = chart_series({"t": t, "roll": np.radians([0.0, 1.0, -1.0, 0.5, 0.2])}, "roll", truss)
    assert series[1]["label"] == "roll (deg)" and y[1] == pytest.approx(1.0)
    (_, y, _, _), series, _, _ = chart_series({"t": t, "pitch": w}, "pitch", truss)   # micro-radians, not 0.0000 deg
    assert series[1]["label"] == "pitch (µrad)" and y[3] == pytest.approx(3.0)
    _, _, title, _ = chart_series({"t": t, "w_mid": 0.3 + w}, "w_mid", load_scene("paper"))
    assert title == "w_mid: plate midpoint deflection (mm)"


def test_the_truss_is_called_a_truss():
    truss, paper = load_scene("mt-truss"), load_scene("paper")
    assert modes_label(truss) == "Truss modes" and modes_label(paper) == "Plate modes"
    assert w_mid_title(truss) == "truss mid-length deflection"
    assert "truss mid-length by **" in eta1_equivalent_text(2.0, 1e-6, truss)
    assert "plate midpoint by **-304 mm**" in eta1_equivalent_text(-20.0, 0.0152, paper)


def test_slider_units_read_as_people_write_them():
    assert time_scale_text(5.0) == "5x" and time_scale_text(0.1) == "0.1x"
    assert time_scale_options(5.0)[:3] == ("0.1x", "0.2x", "0.5x") and "3x" in time_scale_options(3.0)
    assert stiffness_text(load_scene("paper"), 1.0) == "**1x E0**: E = 69.0 GPa"
    assert stiffness_text(load_scene("paper"), 10 ** 0.5) == "**3.16x E0**: E = 218 GPa"
    truss = stiffness_text(load_scene("mt-truss"), 2.0)
    assert truss.startswith("**2x the preset's**: EI_z = 6.00 GN m²") and "GJ = 300 MN m²" in truss


def test_fixed_step_methods_show_their_step_not_a_tolerance():
    fast = load_scene("paper-fast")
    text = method_text(fast, "trig4", keeps_constraints=True)
    assert "dt 0.1 s" in text and "tol" not in text and "solves the constraints itself" in text
    assert "tol 1e-09" in method_text(load_scene("paper"), "dop853")


def test_the_status_line_starts_with_the_state():
    model = object()
    assert state_words(Snapshot(model=model, playing=True)) == "**playing**"
    assert state_words(Snapshot(model=model, playing=False)) == "**paused**"
    assert state_words(Snapshot(model=model, stopped="contact A left the plate at t = 3 s")).startswith(
        "**stopped (contact A left the plate")
    assert state_words(Snapshot(model=model, halted=True, error="ValueError: x")) == "**stopped (ValueError: x)**"
    assert state_words(Snapshot(model=model, playing=False, viewing=True, t=3.0, live_t=9.0)).startswith("**paused**")


def test_a_chart_reads_in_one_angle_unit_per_preset_and_ticks_below_1000():
    """A preset's angle charts keep one unit from run to run (degrees on a plate, a power of a thousand of them
    for a tiny angle; µrad on the truss), and no chart reads 1000 or more, nor below 0.01, in its unit (a tick
    "2,000" had its minus sign cut off; 0.0025 deg read "0.003" beside 0.003)."""
    t = np.linspace(0.0, 1.0, 5)
    truss, paper = load_scene("mt-truss"), load_scene("paper")
    for scale in (1e-9, 1e-7, 1e-5, 1e-2):                          # four runs of the paper's preset, rad
        (_, y, _, _), series, _, _ = chart_series({"t": t, "roll": scale * np.array([0, 1, -1, 0.5, 0.2])}, "roll",
                                                  paper, keep="µrad")
        assert series[1]["label"].endswith("deg)") and 0.01 <= np.max(np.abs(y)) < 1000.0, series[1]["label"]
    assert series[1]["label"] == "roll (deg)"                      # 0.57 deg: degrees themselves
    _, series, _, _ = chart_series({"t": t, "roll": 1e-2 * np.array([0, 1, -1, 0.5, 0.2])}, "roll", truss,
                                   keep="deg")
    assert series[1]["label"] == "roll (deg)"                      # 10 mrad: past the truss's µrad, read in deg
    w = 2.5e-3 * np.array([0, 1, -1, 0.5, 0.2])
    (_, y, _, _), series, _, _ = chart_series({"t": t, "w_mid": w}, "w_mid", truss, keep="µm")
    assert series[1]["label"] == "w_mid (mm)" and np.max(np.abs(y)) < 1000.0
