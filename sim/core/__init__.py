"""Layer 1, core: what every other layer uses and nothing of the model: exceptions, rotations, state layouts,
the structured saddle-point solve, shared numerical tolerances, the version.
"""
