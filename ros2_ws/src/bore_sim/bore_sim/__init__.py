"""Dynamics library, module simulations and PyBullet simulator of the bore propagator."""
