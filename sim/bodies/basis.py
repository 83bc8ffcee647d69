"""Modal bases: assumed modes of the flexible body (paper Eq. 11, 26-28).

A basis maps material coordinates of the body's reference surface to vector-valued
mode shapes.  Every basis implements :class:`ModalBasis`:

* ``frequencies`` (NM,) natural frequencies Omega in rad/s, in mode order;
* ``evaluate(x, y)`` for P material points, returning a :class:`ModalSample` with
  ``u`` (P, 3, NM) mode displacements in m per (sqrt(kg) m) of modal amplitude,
  ``ux``, ``uy`` (P, 3, NM) their first derivatives along the material x and y
  axes (1/sqrt(kg)), and ``uxx``, ``uxy``, ``uyy`` (P, 3, NM) second derivatives;
* ``rotation(sample)`` (P, 3, NM): the small rotation (rad per modal unit) of the
  material frame at each point, used to build the p frame (paper Eq. 5, 8).

Modal amplitudes eta are in sqrt(kg) m: the modes are mass-normalised,
``integral(phi_i . phi_k dm) = delta_ik``.

The analytic simply supported plate (:class:`SimplySupportedPlate`) is the first
implementation: ``u = (0, 0, psi_ik)`` with ``psi_ik`` of Eq. 27 and ``Omega_ik`` of
Eq. 28, generalised to a rectangle ``a x b``.
"""
from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from ..core.errors import SceneError


@dataclass(frozen=True)
class ModalSample:
    """Mode shapes and their spatial derivatives at P material points.

    All arrays are (P, 3, NM); components in the body frame b1; units m per
    sqrt(kg) m of amplitude for ``u``, per metre more for each derivative.
    """

    u: np.ndarray
    ux: np.ndarray
    uy: np.ndarray
    uxx: np.ndarray
    uxy: np.ndarray
    uyy: np.ndarray


class ModalBasis(Protocol):
    """What the model needs of a body's assumed modes."""

    frequencies: np.ndarray
    labels: tuple[str, ...]
    length_x: float
    length_y: float

    def evaluate(self, x: np.ndarray, y: np.ndarray) -> ModalSample: ...

    def rotation(self, sample: ModalSample) -> np.ndarray: ...


def _candidates(n_modes: int, length_x: float, length_y: float) -> tuple[list, bool]:
    square = length_x == length_y
    m = int(np.ceil(np.sqrt(n_modes))) + 2
    cand = []
    for i in range(1, 2 * m + 1):
        for k in range(1, 2 * m + 1):
            key = i * i + k * k if square else (i / length_x) ** 2 + (k / length_y) ** 2
            cand.append((key, -i, (i, k)))
    cand.sort()
    return cand, square


def split_pair_notice(n_modes: int, length_x: float, length_y: float) -> str | None:
    """The warning text when ``n_modes`` keeps one mode of an equal-frequency pair, else None."""
    cand, square = _candidates(n_modes, length_x, length_y)
    if n_modes >= len(cand):
        return None
    last, nxt = cand[n_modes - 1][0], cand[n_modes][0]
    if (last == nxt) if square else np.isclose(last, nxt, rtol=1e-12):
        return (f"plate.modes = {n_modes} keeps mode {cand[n_modes - 1][2]} but drops mode "
                f"{cand[n_modes][2]} of the same frequency; the response loses that symmetry")
    return None


def unsplit_mode_count(n_modes: int, length_x: float, length_y: float) -> int:
    """The largest mode count <= ``n_modes`` of the simply supported rectangle (a x b, m) that keeps every
    equal-frequency pair whole (:func:`split_pair_notice` has nothing to say of it); at least 1."""
    for k in range(n_modes, 0, -1):
        if split_pair_notice(k, length_x, length_y) is None:
            return k
    return 1


def select_plate_modes(n_modes: int, length_x: float, length_y: float) -> list[tuple[int, int]]:
    """The ``n_modes`` lowest (i, k) modes of a simply supported rectangle.

    Ordered by the frequency key ``(i/a)^2 + (k/b)^2`` -- for the square plate the
    integer key ``i^2 + k^2`` -- with ties broken by ``-i``, so the four lowest
    modes of the square are (1,1), (2,1), (1,2), (2,2) as in the paper
    (eta1 = gamma11, eta2 = gamma21, eta3 = gamma12, eta4 = gamma22).  A warning
    (:func:`split_pair_notice`) is issued when ``n_modes`` keeps one mode of an
    equal-frequency pair and drops the other.
    """
    if not (isinstance(n_modes, (int, np.integer)) and n_modes >= 1):
        raise SceneError("plate.modes", n_modes, "must be an integer >= 1")
    cand, _ = _candidates(n_modes, length_x, length_y)
    notice = split_pair_notice(n_modes, length_x, length_y)
    if notice:
        warnings.warn(notice, stacklevel=2)
    return [c[2] for c in cand[:n_modes]]


class SimplySupportedPlate:
    """Mass-normalised modes of a uniform simply supported rectangular plate.

    ``psi_ik(x, y) = 2 / sqrt(a b mu h) sin(i pi x / a) sin(k pi y / b)``
    (paper Eq. 27 with a = b), transverse only, ``u = psi e3``.
    ``Omega_ik^2 = D/(mu h) [(i pi/a)^2 + (k pi/b)^2]^2`` with
    ``D = E h^3 / (12 (1 - nu^2))`` (Eq. 28).

    Parameters
    ----------
    length_x, length_y : float
        Plate sides a, b in m.
    thickness : float
        h in m.
    density : float
        mu in kg/m^3.
    youngs_modulus : float
        E in Pa.
    poisson_ratio : float
        nu, dimensionless.
    modes : sequence of (i, k)
        Half-wave numbers along x and y, in mode order.
    """

    #: The modes move the plate along its normal only (``u = psi e3``).
    in_plane = False

    def __init__(self, length_x, length_y, thickness, density, youngs_modulus, poisson_ratio, modes):
        self.length_x = float(length_x)
        self.length_y = float(length_y)
        self.modes = tuple((int(i), int(k)) for i, k in modes)
        self.labels = tuple(f"{i}{k}" for i, k in self.modes)
        ik = np.array(self.modes, dtype=float)
        self.kx = ik[:, 0] * np.pi / self.length_x  # (NM,) rad/m
        self.ky = ik[:, 1] * np.pi / self.length_y
        self.amplitude = 2.0 / np.sqrt(self.length_x * self.length_y * density * thickness)
        rigidity = youngs_modulus * thickness**3 / (12.0 * (1.0 - poisson_ratio**2))
        self.frequencies = np.sqrt(rigidity / (density * thickness)) * (self.kx**2 + self.ky**2)
        self.frequencies.setflags(write=False)
        #: The harmonics ``i pi / a`` (I,) and ``k pi / b`` (K,) rad/m up to the highest of the modes, and each
        #: mode's zero-based (i - 1, k - 1) (NM, 2) into them: ``kx = harmonics_x[harmonic_index[:, 0]]``.
        self.harmonic_index = ik.astype(int) - 1
        imax, kmax = self.harmonic_index.max(axis=0) + 1
        self.harmonics_x = np.arange(1, imax + 1) * np.pi / self.length_x
        self.harmonics_y = np.arange(1, kmax + 1) * np.pi / self.length_y

    @property
    def n_modes(self) -> int:
        return len(self.modes)

    def kernel_table(self, n_cart: int = 0):
        """This plate for the compiled step's point evaluation (:func:`tricontact.sim.kernel.points._sines_points`):
        its :class:`tricontact.sim.kernel.Sines`, with ``n_cart`` modes after its own that move no point of it (a
        flexible cart's: harmonic 1, wavenumber 0; their amplitude is 0 in ``amp``)."""
        from ..kernel import Sines, writable
        index = np.concatenate([self.harmonic_index, np.zeros((n_cart, 2), dtype=int)])
        pad = np.zeros(n_cart)
        return Sines(writable(self.harmonics_x), writable(self.harmonics_y), writable(index[:, 0], np.int64),
                     writable(index[:, 1], np.int64), writable(np.concatenate([self.kx, pad])),
                     writable(np.concatenate([self.ky, pad])),
                     np.empty((4, 1, max(self.harmonics_x.size, self.harmonics_y.size))))

    def evaluate(self, x, y) -> ModalSample:
        """Modes and derivatives at material points ``(x[j], y[j])`` (m); arrays (P, 3, NM)."""
        x = np.atleast_1d(np.asarray(x, dtype=float))[:, None]
        y = np.atleast_1d(np.asarray(y, dtype=float))[:, None]
        c = self.amplitude
        sx, cx = np.sin(self.kx * x), np.cos(self.kx * x)
        sy, cy = np.sin(self.ky * y), np.cos(self.ky * y)
        kx, ky = self.kx, self.ky
        out = np.zeros((6, x.shape[0], 3, kx.shape[0]))   # one allocation for the six arrays
        z = out[:, :, 2, :]
        np.multiply(sx, sy, out=z[0])
        z[0] *= c
        np.multiply(cx, sy, out=z[1])
        z[1] *= c * kx
        np.multiply(sx, cy, out=z[2])
        z[2] *= c * ky
        np.multiply(z[0], -kx * kx, out=z[3])
        np.multiply(cx, cy, out=z[4])
        z[4] *= c * kx * ky
        np.multiply(z[0], -ky * ky, out=z[5])
        return ModalSample(*out)

    def rotation(self, sample: ModalSample) -> np.ndarray:
        """Small rotation of the mid-surface frame, (P, 3, NM) rad per modal unit.

        For a Kirchhoff plate the normal turns by ``(dw/dy, -dw/dx)`` about x and y;
        the in-plane part is the membrane rotation ``(du_y/dx - du_x/dy)/2``.
        """
        return mid_surface_rotation(sample)

    def sine_tables(self, xs: np.ndarray, ys: np.ndarray):
        """Separable tables for fast grid evaluation of the deflection.

        Returns ``(Sx, Sy, index)``: ``Sx`` (nx, I) = sin(i pi x / a) for i = 1..I,
        ``Sy`` (ny, K) likewise, and ``index`` (NM, 2) the zero-based (i-1, k-1) of
        each mode, so that ``w(grid) = c Sx E Sy^T`` with ``E[i-1, k-1] = eta``.
        """
        return (np.sin(np.outer(xs, self.harmonics_x)), np.sin(np.outer(ys, self.harmonics_y)),
                self.harmonic_index)


def mid_surface_rotation(sample: ModalSample) -> np.ndarray:
    """Rotation vector of the mid-surface frame from the displacement gradient, (P, 3, NM)."""
    rot = np.empty_like(sample.u)
    rot[:, 0, :] = sample.uy[:, 2, :]
    rot[:, 1, :] = -sample.ux[:, 2, :]
    rot[:, 2, :] = 0.5 * (sample.ux[:, 1, :] - sample.uy[:, 0, :])
    return rot
