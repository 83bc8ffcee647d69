"""Layer 9, io: trajectories as files (CSV) and pictures (the paper's Fig. 4).
"""
