"""Numbers for people: SI prefixes, significant digits, 1-2-5 rounding (pure functions, no viser).

Everything the UI prints or plots passes through here, so a force of 0.004 N reads
"4.00 mN" and not "0.00", and a chart of w_mid on the truss (about 1e-6 m) is drawn in
micrometres with a readable axis.
"""
from __future__ import annotations

import math

#: SI prefixes by power of ten (multiples of 3) the UI uses, from pico to giga.
PREFIXES = {-12: "p", -9: "n", -6: "µ", -3: "m", 0: "", 3: "k", 6: "M", 9: "G"}
#: Significant digits of a printed physical value.
DIGITS = 3


def prefix_for(magnitude: float) -> tuple[str, float]:
    """The SI prefix for values of size ``magnitude`` and the factor that scales SI values into it.

    ``magnitude`` 3.2e-6 -> ("µ", 1e6): 3.2 µ; 0 or not finite -> ("", 1).  The value times the
    factor lies in [1, 1000) for magnitudes within the prefixes' span.
    """
    if not math.isfinite(magnitude) or magnitude <= 0.0:
        return "", 1.0
    e = 3 * math.floor(math.log10(magnitude * (1 + 1e-12)) / 3)
    e = min(max(e, min(PREFIXES)), max(PREFIXES))
    return PREFIXES[e], 10.0 ** (-e)


def si(value: float, unit: str, digits: int = DIGITS) -> str:
    """``value`` (SI) with ``digits`` significant digits and an SI prefix: ``si(-0.00412, "N")`` ->
    "-4.12 mN"; exactly zero -> "0 N"; nan -> "n/a"."""
    if value is None or not math.isfinite(value):
        return "n/a"
    if value == 0.0:
        return f"0 {unit}"
    rounded = float(f"{value:.{digits - 1}e}")       # rounding may carry into the next prefix (999.6 -> 1000)
    prefix, factor = prefix_for(abs(rounded))
    scaled = rounded * factor
    decimals = max(0, digits - 1 - int(math.floor(math.log10(abs(scaled)))))
    return f"{scaled:.{decimals}f} {prefix}{unit}"


def si_vector(values, unit: str, digits: int = DIGITS) -> str:
    """A vector with one prefix for all its components, chosen by the largest: "(1.20, -0.03, 4.56) mN"."""
    vals = [float(v) for v in values]
    big = max((abs(v) for v in vals if math.isfinite(v)), default=0.0)
    if big == 0.0:
        return "(" + ", ".join("0" for _ in vals) + f") {unit}"
    prefix, factor = prefix_for(big)
    decimals = max(0, digits - 1 - int(math.floor(math.log10(big * factor))))
    parts = [f"{v * factor:.{decimals}f}" for v in vals]
    parts = [x[1:] if x.startswith("-") and not x.strip("-0.") else x for x in parts]   # no "-0.00"
    return "(" + ", ".join(parts) + f") {prefix}{unit}"


def nice_125(x: float, up: bool = True) -> float:
    """The 1-2-5 number (1, 2, 5, 10, 20, ...) at or above ``x`` (``up``) or at or below it; x > 0."""
    if not math.isfinite(x) or x <= 0.0:
        return 1.0
    e = math.floor(math.log10(x))
    steps = (1.0, 2.0, 5.0, 10.0)
    m = x / 10.0 ** e
    if up:
        pick = next(s for s in steps if s >= m * (1 - 1e-12))
    else:
        pick = [s for s in steps if s <= m * (1 + 1e-12)][-1]
    return pick * 10.0 ** e


def factor_text(x: float) -> str:
    """A multiplier as people write it: 5 -> "5x", 0.2 -> "0.2x", 31.62 -> "31.6x"."""
    return f"{float(f'{x:.3g}'):g}x"


__all__ = ["PREFIXES", "DIGITS", "prefix_for", "si", "si_vector", "nice_125", "factor_text"]
