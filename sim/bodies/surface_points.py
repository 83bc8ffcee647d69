"""A body's modes at the three contact points of K states at once: one point evaluation per kind of body.

:func:`body_points` gives, for the material points ``P`` (K, 3, 2) m of K states' feet A, B, C, the mode shapes
``U`` (K, 3, 3, NM) (b1 components per foot) and ``at(d, e)`` (K, 3, 3): the derivative ``d`` of
:data:`DERIVATIVES` of the displacement field ``u = U e`` (paper Eq. 11) for modal amplitudes ``e`` (K, NM).
The analytic plate (paper Eq. 27) is evaluated from sine tables (:class:`SineTables`: the sines of its I + K
harmonics, gathered per mode, transverse only); any other basis (an FE plate, a mode file, the truss) through its
own ``evaluate``: the general runs' evaluation.  A trig run's goes through the compiled step's own
(:func:`kernel_points`), so that its steps and its channels share one point evaluation per body kind.  A flexible
cart's modes are columns after the plate's that move no point of it.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from numpy.lib.stride_tricks import as_strided

from .basis import SimplySupportedPlate

#: The derivatives of :class:`tricontact.sim.bodies.basis.ModalSample`: displacement, slopes, curvatures.
DERIVATIVES = ("u", "x", "y", "xx", "xy", "yy")


@dataclass(frozen=True)
class SineTables:
    """The analytic plate's modes ``psi = amp sin(kx x) sin(ky y)`` as tables, with ``n_cart`` zero columns after
    them (a flexible cart's modes: amplitude 0, harmonic 1).

    kx, ky : (NM,) rad/m the modes' wavenumbers; amp : (NM,) 1/sqrt(kg) their amplitude;
    ii, kk : (NM,) int each mode's harmonic index into hx, hy : (I,), (K,) rad/m the harmonics ``i pi / a``,
    ``k pi / b``.
    """

    kx: np.ndarray
    ky: np.ndarray
    amp: np.ndarray
    ii: np.ndarray
    kk: np.ndarray
    hx: np.ndarray
    hy: np.ndarray


def sine_tables(basis) -> SineTables | None:
    """The :class:`SineTables` of a basis whose plate is the analytic one (a flexible cart's modes after it), else
    None."""
    plate = getattr(basis, "plate", basis)   # a flexible cart's modes come after the plate's (WithCartModes)
    if not isinstance(plate, SimplySupportedPlate):
        return None
    return _tables(plate, len(basis.frequencies) - len(plate.frequencies))


@lru_cache(maxsize=16)
def _tables(plate: SimplySupportedPlate, n_cart: int) -> SineTables:
    pad = np.zeros(n_cart)
    index = np.concatenate([plate.harmonic_index, np.zeros((n_cart, 2), dtype=int)])
    arrays = (np.concatenate([plate.kx, pad]), np.concatenate([plate.ky, pad]),
              np.concatenate([np.broadcast_to(plate.amplitude, plate.kx.shape), pad]), index[:, 0], index[:, 1],
              plate.harmonics_x.copy(), plate.harmonics_y.copy())
    for a in arrays:                         # shared by every caller (cached)
        a.setflags(write=False)
    return SineTables(*arrays)


class SinePoints:
    """The analytic plate (``u = psi e3``) at the points ``P`` (K, 3, 2) m, from the products of the sines and
    cosines (K, 3, NM) of ``kx x`` and ``ky y``: ``U`` and ``at`` (module docstring)."""

    def __init__(self, tables: SineTables, P: np.ndarray):
        (sx, cx), (sy, cy) = _sines(tables, P)
        a, kx, ky = tables.amp, tables.kx, tables.ky
        ss = sx * sy
        self._z = dict(u=(ss, a), x=(cx * sy, kx * a), y=(sx * cy, ky * a), xx=(ss, -kx * kx * a),
                       xy=(cx * cy, kx * ky * a), yy=(ss, -ky * ky * a))
        self.U = _normal(a * ss)

    def at(self, d: str, e: np.ndarray) -> np.ndarray:
        table, factor = self._z[d]
        return _normal(np.einsum("kpm,km->kp", table, factor * e))


class EvaluatedPoints:
    """A body at the points ``P`` (K, 3, 2) m from arrays of its modes there, per derivative of
    :data:`DERIVATIVES` (K, 3, 3, NM) each, or of a ``transverse`` body (``u = psi e3``) their normal components
    (K, 3, NM), times the modes' scale ``amp`` (NM,): ``U`` and ``at`` (module docstring).  Any basis through its
    own point evaluation (``basis.evaluate``: :meth:`of_basis`), or the compiled step's (:func:`kernel_points`)."""

    def __init__(self, arrays: dict, amp: np.ndarray | float = 1.0, transverse: bool = False):
        self._d, self._amp, self._transverse = arrays, amp, transverse
        self.U = _normal(arrays["u"] * amp) if transverse else arrays["u"] * amp

    @classmethod
    def of_basis(cls, basis, P: np.ndarray) -> "EvaluatedPoints":
        K = P.shape[0]
        smp = basis.evaluate(P[..., 0].ravel(), P[..., 1].ravel())
        transverse = getattr(basis, "in_plane", None) is False
        arrays = (smp.u, smp.ux, smp.uy, smp.uxx, smp.uxy, smp.uyy)
        return cls({d: a.reshape(K, 3, 3, -1)[:, :, 2] if transverse else a.reshape(K, 3, 3, -1)
                    for d, a in zip(DERIVATIVES, arrays)}, transverse=transverse)

    def at(self, d: str, e: np.ndarray) -> np.ndarray:
        if self._transverse:
            return _normal(np.einsum("kpn,kn->kp", self._d[d], self._amp * e))
        return np.einsum("kpcn,kn->kpc", self._d[d], self._amp * e)


def kernel_points(points_at, surface, amp: np.ndarray, P: np.ndarray, transverse: bool) -> EvaluatedPoints:
    """The body at the points ``P`` (K, 3, 2) m through the compiled step's own point evaluation: ``points_at``
    (:func:`tricontact.sim.kernel.points.points_at`, compiled or its plain copy) of the body's ``surface``
    (:class:`tricontact.sim.kernel.Surface`: the tables of its ``kernel_table``), whose shapes are per unit of
    ``amp`` (NM,); ``transverse``: the body's modes move its face along its normal only, and the kind writes the
    normal components alone, so its three components share one plane (n, NM) per array (a zero stride).  The arrays
    are passed strided either way: numba compiles ``points_at`` once."""
    K, nm = P.shape[0], amp.size
    n = 3 * K
    if transverse:
        planes = np.empty((6, n, nm))
        s0, s1, s2 = planes.strides
        U, UX, UY = (as_strided(plane, (n, 3, nm), (s1, 0, s2)) for plane in planes[:3])
        C = as_strided(planes[3:], (n, 3, 3, nm), (s1, s0, 0, s2))
    else:                                           # (the last column dropped: strided as above)
        U, UX, UY = np.zeros((3, n, 3, nm + 1))[..., :nm]
        C = np.zeros((n, 3, 3, nm + 1))[..., :nm]
    points_at(surface, np.ascontiguousarray(P, dtype=float).reshape(n, 2), U, UX, UY, C)
    if transverse:
        return EvaluatedPoints({d: a.reshape(K, 3, nm) for d, a in zip(DERIVATIVES, planes)}, amp, True)
    arrays = (U, UX, UY, C[:, 0], C[:, 1], C[:, 2])
    return EvaluatedPoints({d: a.reshape(K, 3, 3, nm) for d, a in zip(DERIVATIVES, arrays)}, amp)


def body_points(basis, P: np.ndarray) -> SinePoints | EvaluatedPoints:
    """The body's modes at the points ``P`` (K, 3, 2) m: its kind's point evaluation (module docstring)."""
    tables = sine_tables(basis)
    return EvaluatedPoints.of_basis(basis, P) if tables is None else SinePoints(tables, P)


def _sines(tables: SineTables, P: np.ndarray):
    """``sin, cos`` of ``kx x`` and of ``ky y`` per mode at the points ``P`` (..., 2) m: two (2, ..., NM) arrays,
    from the harmonics' sines gathered per mode."""
    lead = P.shape[:-1]
    out = []
    for h, idx, c in ((tables.hx, tables.ii, P[..., 0]), (tables.hy, tables.kk, P[..., 1])):
        t = np.empty((2, *lead, h.size))
        arg = np.multiply.outer(c, h)
        np.sin(arg, out=t[0])
        np.cos(arg, out=t[1])
        out.append(t.take(idx, axis=-1))
    return out


def _normal(z: np.ndarray) -> np.ndarray:
    """The vectors ``z e3`` (K, 3, 3, ...) of normal components z (K, 3, ...)."""
    out = np.zeros(z.shape[:2] + (3,) + z.shape[2:])
    out[:, :, 2] = z
    return out
