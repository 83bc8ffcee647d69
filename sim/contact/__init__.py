"""Layer 5, contact: the cart's hinge kinematics (Eq. 1-10) and the three moving contacts (Eq. 15-24):
constraint residual, Jacobians, elimination of xi_dot, the planar extension.
"""
