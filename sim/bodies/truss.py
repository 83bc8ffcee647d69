"""Assumed modes of a long cantilevered truss segment carrying two rails (paper Sec. VII).

The Space Station truss is modelled as a uniform Euler-Bernoulli beam of length L
along the material x axis, clamped at x = 0 (the station's core side) and free at
x = L, with a rigid, doubly symmetric cross-section.  Its modes are

* bending in z (the rail face's normal): deflection ``w(x) = W_n(x)``;
* bending in y (across the face, in its plane): deflection ``v(x) = W_n(x)``;
* St-Venant torsion about the beam axis: twist angle ``theta(x) = T_n(x)``,

with the clamped-free beam functions (Blevins, *Formulas for Natural Frequency and
Mode Shape*, Table 8-1; Meirovitch, *Elements of Vibration Analysis*, Sec. 5.10)

    W_n = cosh(b x) - cos(b x) - sigma_n (sinh(b x) - sin(b x)),   1 + cos(bL) cosh(bL) = 0,
    sigma_n = (cosh bL + cos bL) / (sinh bL + sin bL),           Omega_n = b^2 sqrt(EI / mu),

and the fixed-free torsion modes ``T_n = sin(k x)``, ``k = (2n - 1) pi / (2 L)``,
``Omega_n = k sqrt(GJ / J_p)``.

Body frame b1 (the same conventions as the plate): material x along the truss, y across
its rail face, z the face's normal pointing toward the Mobile Transporter; the rail face
is the material surface z = 0, 0 <= x <= L, 0 <= y <= width, and the contact code sees
the truss through that face exactly as it sees the plate's mid-surface.  The beam axis
(elastic axis = mass axis, a doubly symmetric section) runs at y = width / 2, at a depth
``axis_depth`` = d below the face (z = -d).  A face point (x, y, 0) sits at the offset
(0, Y, d) from the axis, Y = y - width / 2, and a rigid section turning by the small
rotation psi moves it by ``psi x (0, Y, d)``:

=============  ================================  =====================
mode family    displacement u of (x, y, 0)       section rotation psi
=============  ================================  =====================
bending z      ``(-d w', 0, w)``                 ``(0, -w', 0)``
bending y      ``(-Y v', v, 0)``                 ``(0, 0, v')``
torsion        ``(0, -d theta, Y theta)``        ``(theta, 0, 0)``
=============  ================================  =====================

so the face's axial displacements from bending enter the contact geometry (the rails
stretch and shorten as the truss bends).  ``rotation`` returns psi, the rotation of the
rigid section: the p frame of the hinge chain turns with the section through node p.

Mass normalisation (stated, Euler-Bernoulli): ``integral_0^L mu W_i W_k dx = delta_ik``
for each bending family (mu the mass per length, kg/m) and ``integral_0^L J_p T_i T_k dx
= delta_ik`` for torsion (J_p the polar mass moment of inertia per length about the axis,
kg m).  The section's rotary inertia in bending (the kinetic energy of the axial motion
``-d w'``, ``-Y v'``) is neglected, as Euler-Bernoulli theory does; with it, the families
would still be mutually orthogonal by the section's symmetry.  Amplitudes are then in
sqrt(kg) m (bending) and sqrt(kg m^2) rad (torsion): in both cases ``eta`` with unit
modal mass and modal stiffness Omega^2, as the model expects.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from .basis import ModalSample
from ..core.errors import SceneError

#: Mode families, in the tie-break order of equal frequencies.
FAMILIES = ("z", "y", "t")


def cantilever_roots(n: int) -> np.ndarray:
    """The first ``n`` roots b_n L of ``1 + cos(x) cosh(x) = 0`` (1.8751, 4.6941, 7.8548, ...).

    Solved as ``cos x + 1 / cosh x = 0`` (no overflow), bracketed in
    ((k - 1/2) pi - 1, (k - 1/2) pi + 1) around the asymptote (2k - 1) pi / 2.
    """
    f = lambda x: np.cos(x) + 1.0 / np.cosh(x)
    return np.array([brentq(f, (k - 0.5) * np.pi - 1.0 + 1e-9 * (k == 1), (k - 0.5) * np.pi + 1.0, xtol=1e-15,
                            rtol=4 * np.finfo(float).eps) for k in range(1, n + 1)])


def cantilever_constants(beta_l) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The x-independent parts of :func:`cantilever_shape` for the roots ``beta_l`` (b L): sigma, and
    the numerator N and denominator D of ``A e^z = N e^(z - bL) / D`` (each shaped like beta_l).

    1 - sigma = N / (sinh bL + sin bL) with N = sin bL - cos bL - e^-bL (since sinh - cosh = -e^-bL);
    A e^z = N e^z / (2 (sinh bL + sin bL)) = N e^(z - bL) / (1 - e^-2bL + 2 e^-bL sin bL).
    """
    beta_l = np.asarray(beta_l, dtype=float)
    e = np.exp(-beta_l)
    sinh_l_plus_sin = 0.5 * (1.0 - e * e) / e + np.sin(beta_l)      # sinh bL + sin bL
    sigma = (0.5 * (1.0 + e * e) / e + np.cos(beta_l)) / sinh_l_plus_sin
    return sigma, np.sin(beta_l) - np.cos(beta_l) - e, 1.0 - e * e + 2.0 * e * np.sin(beta_l)


def cantilever_shape(beta_l, length: float, x: np.ndarray) -> np.ndarray:
    """Clamped-free beam function W and its first three x-derivatives, (4, P).

    ``beta_l`` may be an array broadcasting against ``x`` (e.g. x (P, 1), beta_l (NB,):
    result (4, P, NB)).

    ``W(0) = W'(0) = 0``, ``W''(L) = W'''(L) = 0``, ``W(L) = 2 (-1)^(n+1)``,
    ``integral_0^L W^2 dx = L``.  Written without cancellation: with z = b x,
    ``cosh z - sigma sinh z = A e^z + B e^-z``, ``A = (1 - sigma) / 2``,
    ``B = (1 + sigma) / 2``, and ``A e^z`` computed from ``1 - sigma``'s closed form
    so that ``e^(z - bL)`` never overflows (accurate for any mode number).
    """
    beta_l = np.asarray(beta_l, dtype=float)
    b = beta_l / length
    z = b * np.asarray(x, dtype=float)
    sigma, numerator, denominator = cantilever_constants(beta_l)
    Aez = numerator * np.exp(z - beta_l) / denominator
    Bez = 0.5 * (1.0 + sigma) * np.exp(-z)
    c, s = np.cos(z), np.sin(z)
    return np.array([Aez + Bez - c + sigma * s,
                     b * (Aez - Bez + s + sigma * c),
                     b**2 * (Aez + Bez + c - sigma * s),
                     b**3 * (Aez - Bez - s - sigma * c)])


@dataclass(frozen=True)
class TrussMode:
    """One mode: family ``z`` / ``y`` / ``t``, number n (1-based), wavenumber (1/m), Omega (rad/s)."""

    family: str
    number: int
    wavenumber: float
    frequency: float


class CantileverTruss:
    """Vector-valued assumed modes of a cantilevered truss segment (see the module docstring).

    Parameters
    ----------
    length : float
        L, m (material x from the clamped end 0 to the free end L).
    width : float
        Width of the rail face, m (material y in 0..width; the axis at width / 2).
    axis_depth : float
        d, depth of the beam axis below the rail face, m (>= 0).
    mass_per_length : float
        mu, kg/m.
    polar_inertia_per_length : float
        J_p, polar mass moment of inertia per length about the axis, kg m.
    bending_stiffness_z, bending_stiffness_y : float
        EI for deflection along z (normal to the face) and along y (in its plane), N m^2.
    torsional_stiffness : float
        GJ, N m^2.
    n_modes : int
        The ``n_modes`` lowest modes of the three families together, by frequency (ties
        in the order z, y, t, then by number).
    """

    def __init__(self, length, width, axis_depth, mass_per_length, polar_inertia_per_length,
                 bending_stiffness_z, bending_stiffness_y, torsional_stiffness, n_modes):
        if not (isinstance(n_modes, (int, np.integer)) and n_modes >= 1):
            raise SceneError("plate.modes", n_modes, "must be an integer >= 1")
        self.length_x = float(length)
        self.length_y = float(width)
        self.axis_depth = float(axis_depth)
        self.mass_per_length = float(mass_per_length)
        self.polar_inertia_per_length = float(polar_inertia_per_length)
        L = self.length_x
        roots = cantilever_roots(n_modes)
        cand = []
        for fam, ei in (("z", bending_stiffness_z), ("y", bending_stiffness_y)):
            for n, bl in enumerate(roots, 1):
                cand.append(TrussMode(fam, n, bl, (bl / L) ** 2 * np.sqrt(ei / self.mass_per_length)))
        for n in range(1, n_modes + 1):
            k = (2 * n - 1) * np.pi / (2 * L)
            cand.append(TrussMode("t", n, k, k * np.sqrt(torsional_stiffness / self.polar_inertia_per_length)))
        cand.sort(key=lambda m: (m.frequency, FAMILIES.index(m.family), m.number))
        self.modes = tuple(cand[:n_modes])
        self.labels = tuple(f"{m.family}{m.number}" for m in self.modes)
        self.frequencies = np.array([m.frequency for m in self.modes])
        self.frequencies.setflags(write=False)
        self._bend_norm = 1.0 / np.sqrt(self.mass_per_length * L)          # integral W^2 = L
        self._twist_norm = 1.0 / np.sqrt(self.polar_inertia_per_length * L / 2.0)   # integral sin^2 = L/2
        fam = np.array([m.family for m in self.modes])
        self._z, self._lat, self._tw = fam == "z", fam == "y", fam == "t"
        self._bending = ~self._tw
        self._wavenumbers = np.array([m.wavenumber for m in self.modes])

    @property
    def n_modes(self) -> int:
        return len(self.modes)

    def kernel_table(self, n_cart: int = 0):
        """This truss for the compiled step's point evaluation (:func:`tricontact.sim.kernel.points._truss_point`):
        its :class:`tricontact.sim.kernel.Truss`, ``tb`` (NM, 6) per mode the wavenumber b or k (1/m), sigma, N, D
        (:func:`cantilever_constants`; zeros for torsion), b L and the mass normalisation, ``fam`` (NM,) the index
        of its family in :data:`FAMILIES`, and the face's half width and axis depth (m).  ``n_cart`` must be 0 (a
        flexible cart on the truss is refused by the scene's validation)."""
        from ..kernel import Truss
        if n_cart:
            raise ValueError(f"CantileverTruss.kernel_table: n_cart = {n_cart}; the truss carries a rigid cart only")
        tb = np.zeros((self.n_modes, 6))
        bend, tw = self._bending, self._tw
        bl = self._wavenumbers[bend]
        tb[bend, 0] = bl / self.length_x
        tb[bend, 1], tb[bend, 2], tb[bend, 3] = cantilever_constants(bl)
        tb[bend, 4] = bl
        tb[bend, 5] = self._bend_norm
        tb[tw, 0] = self._wavenumbers[tw]
        tb[tw, 5] = self._twist_norm
        fam = np.array([FAMILIES.index(m.family) for m in self.modes], dtype=np.int64)
        return Truss(tb, fam, np.array([0.5 * self.length_y, self.axis_depth]))

    def axial_functions(self, x) -> np.ndarray:
        """Mass-normalised shape functions of x and three derivatives, (4, P, NM).

        Row 0: W_n / sqrt(mu L) for bending modes, T_n / sqrt(J_p L / 2) for torsion; rows
        1-3 their first, second and third x-derivatives (per m, m^2, m^3).
        """
        x = np.atleast_1d(np.asarray(x, dtype=float))[:, None]
        out = np.empty((4, x.shape[0], self.n_modes))
        tw, bend = self._tw, self._bending
        if tw.any():
            k = self._wavenumbers[tw]
            s, c = np.sin(k * x), np.cos(k * x)
            out[0][:, tw], out[1][:, tw] = self._twist_norm * s, self._twist_norm * k * c
            out[2][:, tw], out[3][:, tw] = -self._twist_norm * k * k * s, -self._twist_norm * k**3 * c
        if bend.any():
            out[:, :, bend] = self._bend_norm * cantilever_shape(self._wavenumbers[bend], self.length_x, x)
        return out

    def evaluate(self, x, y) -> ModalSample:
        """Mode displacements of rail-face points (x, y, 0) and their derivatives, each (P, 3, NM)."""
        x = np.atleast_1d(np.asarray(x, dtype=float))
        Y = np.atleast_1d(np.asarray(y, dtype=float))[:, None] - 0.5 * self.length_y   # (P, 1)
        f, f1, f2, f3 = self.axial_functions(x)
        d = self.axis_depth
        P, nm = f.shape
        u, ux, uy, uxx, uxy, uyy = np.zeros((6, P, 3, nm))
        z, lat, tw = self._z, self._lat, self._tw
        # bending z: u = (-d w', 0, w)
        u[:, 0, z], u[:, 2, z] = -d * f1[:, z], f[:, z]
        ux[:, 0, z], ux[:, 2, z] = -d * f2[:, z], f1[:, z]
        uxx[:, 0, z], uxx[:, 2, z] = -d * f3[:, z], f2[:, z]
        # bending y: u = (-Y v', v, 0)
        u[:, 0, lat], u[:, 1, lat] = -Y * f1[:, lat], f[:, lat]
        ux[:, 0, lat], ux[:, 1, lat] = -Y * f2[:, lat], f1[:, lat]
        uxx[:, 0, lat], uxx[:, 1, lat] = -Y * f3[:, lat], f2[:, lat]
        uy[:, 0, lat] = -f1[:, lat]
        uxy[:, 0, lat] = -f2[:, lat]
        # torsion: u = (0, -d theta, Y theta)
        u[:, 1, tw], u[:, 2, tw] = -d * f[:, tw], Y * f[:, tw]
        ux[:, 1, tw], ux[:, 2, tw] = -d * f1[:, tw], Y * f1[:, tw]
        uxx[:, 1, tw], uxx[:, 2, tw] = -d * f2[:, tw], Y * f2[:, tw]
        uy[:, 2, tw] = f[:, tw]
        uxy[:, 2, tw] = f1[:, tw]
        return ModalSample(u, ux, uy, uxx, uxy, uyy)

    def rotation(self, sample: ModalSample) -> np.ndarray:
        """Small rotation psi of the rigid cross-section at each point, (P, 3, NM) rad per modal unit.

        Read back from the sample column by column: ``psi = (theta, -w', v')`` with
        theta = d u_z / d y of a torsion column, w' = d u_z / d x of a bending-z column and
        v' = d u_y / d x of a bending-y column.
        """
        psi = np.zeros_like(sample.u)
        z, lat, tw = self._z, self._lat, self._tw
        psi[:, 0, tw] = sample.uy[:, 2, tw]
        psi[:, 1, z] = -sample.ux[:, 2, z]
        psi[:, 2, lat] = sample.ux[:, 1, lat]
        return psi


def truss_from_scene(scene) -> CantileverTruss:
    """The truss basis of a scene with ``plate.basis = "truss"`` ([truss] section; extent from [plate])."""
    t, p = scene.truss, scene.plate
    return CantileverTruss(p.length_x, p.length_y, t.axis_depth, t.mass_per_length, t.polar_inertia_per_length,
                           t.bending_stiffness_z, t.bending_stiffness_y, t.torsional_stiffness, p.modes)


def modal_damping(scene, frequencies: np.ndarray) -> np.ndarray:
    """Modal damping coefficients 2 zeta Omega (NM,) 1/s; zeros unless the basis is the truss."""
    if scene.plate.basis != "truss":
        return np.zeros_like(frequencies)
    return 2.0 * scene.truss.damping_ratio * np.asarray(frequencies)
