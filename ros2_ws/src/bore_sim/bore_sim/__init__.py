"""Simulation of the bore propagator: plant.yaml and its loader, the dynamics library, the paper's
module simulations, the PyBullet world, the simulator node and its lockstep core, and the mission
tooling (recording, summary, figures, the in-process loop, bench, sweep).

May import bore_description, bore_msgs and bore_control. The plant (``world``, ``dynamics``,
``plant``) imports no bore_control: it never reads a controller's file. ``bore_sim.bringup`` is the
one-release alias of ``bore_bringup.bringup``, the only import of the package above.
"""
