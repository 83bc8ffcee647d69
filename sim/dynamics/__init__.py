"""Layer 6, dynamics: the equations of motion of each formulation (Eq. 25; approach 1 staged and fused,
approach 2, the inertial check formulation), and assembly onto the constraint manifold.
"""
