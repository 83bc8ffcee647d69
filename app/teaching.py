"""The teaching panel: what the UI shows and what the model leaves out (markdown)."""

#: Markdown of the "About this model" panel.
TEACHING_MARKDOWN = """\
**What you see.** A rigid three-legged cart (orange) rides on a thin, simply supported
aluminium plate (25 m x 25 m x 1 cm), the example of Section V of the paper.
Feet A and B slide along rail 1 (y = 15 m); foot C slides freely over the plate near
rail 2 (y = 19 m). Red discs mark the three moving contact points; the green arrows, the
contact forces the plate exerts on the cart (their scale is under the View folder's
checkbox: the largest force so far is drawn a tenth of the plate long); the yellow line on
the plate, the path of the cart's mass centre in the plate plane. The grid lines are
coloured by the plate's deflection (blue down, grey zero, red up; the bar gives the
range in metres).

**Looking back.** The Timeline keeps the last 100 s of the run. Drag it to pause and show
an earlier instant (the charts mark it with a red dot); *Back to live* plays on; *Resume
from here* starts a new run from the instant shown with the sliders' values (change them
first: a what-if). The export buttons save the history as a replay that plays offline in
any browser, or as a CSV.

**What moves it.** Nothing pushes the cart. The plate starts bent in its first mode
(eta1) and vibrates; the cart rides the moving slopes and drifts along the rails. The
charts show the quantities of the paper's Fig. 4: X of the cart, its roll and pitch,
and the plate's midpoint deflection w_mid.

**Where the energy is.** The Energy folder splits the total energy of the instant shown into
the plate's kinetic energy (1/2 eta_dot^2 summed over its mass-normalised modes), its strain
energy (1/2 Omega^2 eta^2) and the cart's kinetic energy, with a chart of them over the
history; where something does work (a drive, damping, a load, a moving base) it lists each
source's work and the balance E - E0 - W, which stays at rounding level. The Modes folder lists
the most energetic modes; *Animate this mode shape* pauses the run and draws one mode alone.

**The model.** The plate is a sum of assumed modes (its lowest natural modes, with
modal amplitudes eta); the cart is joined to a plate node by a six-degree-of-freedom
hinge; nine constraint equations keep the three feet on the moving plate, and their
Lagrange multipliers are the contact forces. Changing mass, stiffness, modes or the
initial amplitudes restarts the run from a freshly assembled initial state.

**Idealisations.** No gravity, no damping, no friction: contacts are bilateral (a foot
can pull on the plate) and frictionless, so total energy is conserved and its drift
measures the integrator's error. The plate is a linear Kirchhoff plate (small
deflection, transverse modes only); truncating to a few modes ignores the higher ones.

**Methods.** The default run integrates with DOP853 and projects the state back onto
the constraints after every step, so the constraint residual stays at rounding level.
The unstabilised preset integrates at a loose tolerance with no stabilisation, as the
paper warns against: its constraint residual and energy drift away from those of a
reference run of the same method with geometric and energy constraint control (Yoon
et al.), shown beside it. The Method folder picks the integrator, the stabilisation
and the formulation (the paper's approach 1, "eliminated", or approach 2, "augmented").

**View only.** The deflection exaggeration scales the drawn plate and moves the drawn
cart with it (its feet stay on the drawn plate); the simulation is not affected.

**Other presets.** *paper-flexible-cart*: the same plate with a cart whose three legs bend
and stretch (drawn as grey polylines; the exaggeration bends them too), modelled in its mean
axes: the frame that follows the deformed cart's mass centre and mean rotation, in which the
legs' motion carries no momentum of its own, so that the fast trigonometric step runs it. *paper-planar*:
all three feet free over the plate, the cart drifting in x, y and yaw. *paper-rotating-base*:
the plate's base spins slowly about its normal; the scene is drawn in the spinning frame,
and since the base does work the readout shows the energy balance E - E0 - W instead of a
drift. *mt-truss*: the paper's Section VII Mobile Transporter, driven along the rails of a
flexible cantilevered truss by a PD controller (the Drive folder sets its target, speed and
gains; the readout shows s, its reference, the tracking error and the drive force); the
truss bends by micrometres, hence the large exaggeration. FE plate scenes
(`--basis fe`) are drawn from their finite-element modes.
"""
