"""Layer 7, observables: what a state is worth reporting: output channels, contact forces, energies,
the work of non-conservative sources.
"""
