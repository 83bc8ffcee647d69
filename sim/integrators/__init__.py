"""Layer 8, integrators: the formulations as the stepper moves them, the stepper (scipy's contract),
fixed-step methods, the trigonometric step and its compiled kernel.
"""
