"""Numerical tolerances shared by more than one module: one definition each.

Tolerances of one method alone stay beside it (the trigonometric step's Newton solve in
:mod:`tricontact.sim.integrators.trig_core`, the implicit midpoint's in
:mod:`tricontact.sim.integrators.fixed_step`, the null-space method's in
:mod:`tricontact.sim.integrators.formulations`).
"""

# -- putting a state on the constraints (tricontact.sim.dynamics: assembly, augmented, inertial) --
#: Position residual (max |Phi_i|, m) the initial assembly must reach.
ASSEMBLY_TOL = 1e-13
#: Newton iterations allowed for the initial assembly.
ASSEMBLY_MAX_ITER = 40
#: Position residual (m) above which a step's end state is projected onto the constraints.
PROJECTION_TOL = 1e-13
#: Velocity residual (m/s) above which a step's end rates are projected.
VELOCITY_TOL = 1e-14
#: Gauss-Newton iterations allowed per position projection.
PROJECTION_MAX_ITER = 8

# -- a constraint Jacobian that no longer fixes the cart (dense and structured saddle-point solves) --
#: Relative size of the smallest pivot (R's diagonal after row scaling in the dense solve; the
#: Cholesky factor of the unit-diagonal Schur complement in the structured one) below which the
#: constraints are declared singular.
RANK_TOL = 1e-9
