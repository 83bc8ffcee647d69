"""Layer 3, bodies: the flexible and moving bodies a scene can hold, each its own module (analytic plate,
FE plate and mode files, truss, flexible cart, base motion, drive), and the registry that builds them.
"""
