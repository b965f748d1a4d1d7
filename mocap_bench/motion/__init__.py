"""Walking motion: one sequence type, importers, and the learned motion model (paper §2).

The package imports nothing at start-up (``motion.sequence`` pulls in scipy.interpolate,
0.4 s, which tracking never needs); import the modules themselves.
"""
