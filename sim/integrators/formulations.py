"""Formulations: how the state of the same physics is laid out and moved.

Three formulations of the paper's model, each a check on the others (a test makes
them agree to ~1e-13 m over 100 s), and a constraint-exact reduction:

* ``eliminated`` -- approach 1 of the paper's Sec. IV (the default): hinge
  coordinates nu, xi_dot eliminated with four of the nine velocity equations, five
  constraints kept, xi integrated from first-order equations (:mod:`tricontact.sim.dynamics.eliminated`).
* ``augmented`` -- approach 2 (Hwang and Haug): xi as massless extra coordinates,
  all nine constraints, a partitioned saddle-point solve (:mod:`tricontact.sim.dynamics.augmented`).
* ``inertial`` -- the cart in inertial coordinates (position, quaternion),
  sharing nothing with the hinge chain but the modal basis (:mod:`tricontact.sim.dynamics.inertial`).
* ``nullspace`` (made by :class:`NullSpace` for ``--method nullspace``) --
  independent coordinates: the modal amplitudes and one cart coordinate chosen by
  a column-pivoted QR of the constraint Jacobian (paper Refs. 14-15, generalised
  coordinate partitioning); the dependent coordinates and xi are solved from the
  nine constraints by Newton's method at every evaluation, so every stage of the
  integrator lies on the constraints.

Every formulation provides: ``assemble``, ``rhs``, ``project`` (geometric
constraint control), ``outputs`` (the channel values as a dict), ``energy``,
``xi``, ``eta``, ``velocity_index`` (the components that are rates) and
``to_eliminated`` (the equivalent approach-1 state, for the viewer).
"""
from __future__ import annotations

import numpy as np
from scipy.linalg import qr

from ..dynamics import augmented, inertial
from ..core.tolerances import ASSEMBLY_TOL
from ..dynamics.assembly import ProjectionStats, position_system, assemble as assemble_eliminated
from ..dynamics.assembly import project as project_eliminated
from ..dynamics.eliminated import energy as energy_eliminated
from ..dynamics.eliminated import evaluate
from ..core.errors import InputError, SingularConstraints
from ..contact.kinematics import cart_kinematics
from ..model import Model
from ..observables.channel_blocks import channel_outputs, channel_rows
from ..observables.channels import outputs as outputs_eliminated
from ..observables.energy_balance import power_terms
from ..core.rotations import euler123_angles
from ..core.state import MODAL, RIGID, ROTATION, TRANSLATION

#: Newton iterations allowed when the null-space formulation rebuilds its dependent coordinates.
NULLSPACE_MAX_ITER = 12


class Formulation:
    """Interface (see the module docstring); the eliminated formulation's methods by default."""

    name = "eliminated"
    #: Whether ``rhs_baumgarte`` exists.
    supports_baumgarte = True

    def size(self, model: Model) -> int:
        return model.layout.size

    def assemble(self, model: Model, hinge: np.ndarray | None = None) -> np.ndarray:
        """The initial state in this formulation's layout; ``hinge``: the hinge chain's assembled state
        (:func:`tricontact.sim.dynamics.assembly.assemble`), when the caller has it (not assembled twice)."""
        return assemble_eliminated(model)[0] if hinge is None else hinge

    def rhs(self, model: Model, t: float, y: np.ndarray) -> np.ndarray:
        return evaluate(model, y, t).derivative

    def rhs_baumgarte(self, model: Model, t: float, y: np.ndarray, alpha: float, beta: float) -> np.ndarray:
        return evaluate(model, y, t, baumgarte=(alpha, beta)).derivative

    def project(self, model: Model, y: np.ndarray, t: float, stats: ProjectionStats) -> np.ndarray:
        return project_eliminated(model, y, stats, t)

    def outputs(self, model: Model, y: np.ndarray, t: float = np.nan) -> dict:
        return outputs_eliminated(model, y, t)      # t: a drive's reference (tricontact.sim.bodies.drive)

    def energy(self, model: Model, y: np.ndarray) -> float:
        return energy_eliminated(model, y)

    def xi(self, model: Model, y: np.ndarray) -> np.ndarray:
        return y[model.layout.xi]

    def eta(self, model: Model, y: np.ndarray) -> np.ndarray:
        return y[6:model.n_coords]

    def velocity_index(self, model: Model) -> np.ndarray:
        return np.arange(model.layout.size)[model.layout.v]

    def to_eliminated(self, model: Model, y: np.ndarray) -> np.ndarray:
        return y

    def stop(self, model: Model, y: np.ndarray, s_dot: float) -> np.ndarray:
        """The state right after a prescribed travel's velocity jumps to ``s_dot`` (m/s; a buffer stop): the
        plastic impact of :func:`tricontact.sim.dynamics.inertial.stop_impulse`, through the inertial state of
        the same configuration (:func:`tricontact.sim.dynamics.inertial.from_hinge_state` and back)."""
        after = inertial.stop_impulse(model, inertial.from_hinge_state(model, y), s_dot)
        return Inertial().to_eliminated(model, after)

    def power_terms(self, model: Model, y: np.ndarray, t: float) -> np.ndarray:
        """``(P_base, P_drive, P_damping, P_load)`` (4,) W at this formulation's state y at time t (s):
        :func:`tricontact.sim.observables.energy_balance.power_terms` of the hinge chain's state."""
        return power_terms(model, self.to_eliminated(model, y), t)

    def power_rows(self, model: Model, times: np.ndarray, states: np.ndarray) -> np.ndarray:
        """:meth:`power_terms` of K states ``states`` (K, n) at ``times`` (K,) s, (K, 4) W (state by state here;
        a formulation that can, in one block)."""
        return np.array([self.power_terms(model, y, t) for t, y in zip(times, states)]).reshape(len(times), 4)


class Augmented(Formulation):
    name = "augmented"
    supports_baumgarte = False

    def size(self, model):
        return augmented.layout_of(model).size

    def assemble(self, model, hinge=None):
        return augmented.assemble_augmented(model, hinge)

    def rhs(self, model, t, y):
        return augmented.rhs_augmented(model, t, y)

    def project(self, model, y, t, stats):
        return augmented.project_augmented(model, y, t)

    def outputs(self, model, y, t=np.nan):     # t unused: no drive here (refused at scene load)
        return augmented.outputs_augmented(model, y)

    def energy(self, model, y):
        return energy_eliminated(model, self.to_eliminated(model, y))

    def xi(self, model, y):
        return y[augmented.layout_of(model).xi]

    def velocity_index(self, model):
        lay = augmented.layout_of(model)
        idx = np.arange(lay.size)
        return np.concatenate([idx[lay.v], idx[lay.xi_dot]])

    def to_eliminated(self, model, y):
        return augmented.layout_of(model).to_eliminated(model, y)

    def stop(self, model, y, s_dot):
        raise InputError("solver.formulation", self.name, "has no buffer stop (a prescribed travel that ends): "
                         "use eliminated or inertial")


class Inertial(Formulation):
    name = "inertial"
    supports_baumgarte = False

    def size(self, model):
        return inertial.layout_of(model).size

    def assemble(self, model, hinge=None):
        return inertial.assemble_inertial(model, hinge)

    def rhs(self, model, t, y):
        return inertial.rhs_inertial(model, t, y)

    def project(self, model, y, t, stats):
        return inertial.project_inertial(model, y, t)

    def outputs(self, model, y, t=np.nan):     # t: a drive's reference, a base's law (the trig methods run them)
        return channel_outputs(model, y, t)

    def output_rows(self, model, times, states):
        """Rows (K, C) of :func:`tricontact.sim.observables.channels.channel_names` for ``states`` (K, n) at
        ``times`` (K,) s, in blocks (:func:`tricontact.sim.observables.channel_blocks.channel_rows`)."""
        return channel_rows(model, times, states)

    def energy(self, model, y):
        return inertial.energy_inertial(model, y)

    def _slices(self, model):
        return inertial.layout_of(model).slices()

    def xi(self, model, y):
        return y[self._slices(model)["xi"]]

    def eta(self, model, y):
        return y[self._slices(model)["eta"]]

    def velocity_index(self, model):
        s = self._slices(model)
        idx = np.arange(self.size(model))
        return np.concatenate([idx[s[k]] for k in ("v", "omega", "eta_dot", "xi_dot")])

    def stop(self, model, y, s_dot):
        return inertial.stop_impulse(model, y, s_dot)

    def to_eliminated(self, model, y):
        """The hinge state of the same configuration: theta, y by inverting the chain of Eq. 2-3."""
        st = inertial.layout_of(model).unpack(y)
        R = inertial.quat_matrix(st.quat)
        Cp = model.p_rotation.matrix(model.B_p @ st.eta)
        q = np.zeros(model.n_coords)
        q[MODAL] = st.eta
        q[ROTATION] = euler123_angles(Cp.T @ R)
        q[TRANSLATION] = Cp.T @ (st.x + R @ model.r_q - model.r_p - model.U_p @ st.eta)
        v = np.zeros(model.n_coords)
        v[MODAL] = st.eta_dot
        kin = cart_kinematics(model, q, v)
        A = np.vstack([kin.J[3][:, :6], kin.Jw[:, :6]])
        b = np.concatenate([st.v - kin.J[3][:, 6:] @ st.eta_dot, R @ st.omega - kin.Jw[:, 6:] @ st.eta_dot])
        v[RIGID] = np.linalg.solve(A, b)
        return model.layout.pack(q, v, st.xi)


class NullSpace(Formulation):
    """Independent coordinates ``z = [u, eta, u_dot, eta_dot]``, u one cart coordinate.

    One instance per run: it keeps the last reconstructed dependent coordinates as the
    next Newton guess (the reconstruction itself is a function of z alone).
    """

    name = "nullspace"
    supports_baumgarte = False

    def __init__(self, model: Model, y_full: np.ndarray):
        self.model = model
        lay = model.layout
        q, xi = y_full[lay.q], y_full[lay.xi]
        _, Phi_q, Phi_xi = position_system(model, q, xi)
        A = np.hstack([Phi_q[:, :6], Phi_xi])                       # (9, 10): cart coordinates and xi
        _, _, piv = qr(A / np.linalg.norm(A, axis=0), pivoting=True, mode="economic")
        #: Index (0..5) of the independent cart coordinate: the column QR pivots last.
        self.independent = int(piv[-1])
        if self.independent >= 6:
            raise SingularConstraints(0.0, "null-space partition picked a contact coordinate as independent")
        self.dependent = np.array([i for i in range(6) if i != self.independent])
        self._guess = (q.copy(), xi.copy())
        self._y0_full = y_full.copy()

    def size(self, model):
        return 2 * (1 + model.n_modes)

    def reduce(self, y_full: np.ndarray) -> np.ndarray:
        """z from a full approach-1 state."""
        lay = self.model.layout
        q, v = y_full[lay.q], y_full[lay.v]
        k = self.independent
        return np.concatenate([[q[k]], q[MODAL], [v[k]], v[MODAL]])

    def assemble(self, model, hinge=None):
        return self.reduce(self._y0_full)

    def stop(self, model, y, s_dot):
        raise InputError("solver.method", "nullspace", "has no buffer stop (a prescribed travel that ends): use "
                         "another method")

    def to_eliminated(self, model, z, t: float = np.nan):
        """Rebuild the full state: Newton on the nine constraints, then the velocity constraints."""
        nm = model.n_modes
        k, dep = self.independent, self.dependent
        q, xi = self._guess[0].copy(), self._guess[1].copy()
        q[k], q[MODAL] = z[0], z[1:1 + nm]
        for _ in range(NULLSPACE_MAX_ITER):
            Phi, Phi_q, Phi_xi = position_system(model, q, xi)
            if np.max(np.abs(Phi)) <= ASSEMBLY_TOL:
                break
            step = np.linalg.solve(np.hstack([Phi_q[:, dep], Phi_xi]), -Phi)
            q[dep] += step[:5]
            xi += step[5:]
        else:
            raise SingularConstraints(t, f"null-space reconstruction did not converge "
                                         f"(residual {np.max(np.abs(Phi)):.3g} m)")
        self._guess = (q.copy(), xi.copy())
        v = np.zeros(model.n_coords)
        v[k], v[MODAL] = z[1 + nm], z[2 + nm:]
        b = -(Phi_q[:, [k]] @ v[[k]] + Phi_q[:, 6:] @ v[MODAL])
        sol = np.linalg.solve(np.hstack([Phi_q[:, dep], Phi_xi]), b)
        v[dep] = sol[:5]
        return model.layout.pack(q, v, xi)

    def rhs(self, model, t, z):
        nm = model.n_modes
        full = self.to_eliminated(model, z, t)
        a = evaluate(model, full, t).nu_ddot
        return np.concatenate([z[1 + nm:], [a[self.independent]], a[MODAL]])

    def project(self, model, z, t, stats):
        return z

    def outputs(self, model, z, t=np.nan):
        return outputs_eliminated(model, self.to_eliminated(model, z), t)

    def energy(self, model, z):
        return energy_eliminated(model, self.to_eliminated(model, z))

    def xi(self, model, z):
        return self.to_eliminated(model, z)[model.layout.xi]

    def eta(self, model, z):
        return z[1:1 + model.n_modes]

    def velocity_index(self, model):
        return np.arange(1 + model.n_modes, 2 * (1 + model.n_modes))


FORMULATIONS = {f.name: f for f in (Formulation(), Augmented(), Inertial())}
