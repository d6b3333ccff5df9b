"""Dynamics library of the bore propagator (paper Sec. II): spatial algebra, the Euler-Lagrange
models of the anchoring, propulsion and excavation head modules, contact and drilling forces.
Pure numpy/scipy, no rclpy. Paper module frame: x to the drill, y up, pads along +/-z.
"""
