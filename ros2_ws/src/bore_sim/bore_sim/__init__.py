"""Simulation of the bore propagator: plant.yaml and its loader, the dynamics library, the paper's
module simulations, the PyBullet world, the simulator node and its lockstep core, and the mission
tooling (recording, figures, bench, sweep).

May import bore_common, bore_description and bore_msgs: the simulator node and the plant need no more
(the plant never reads a controller's file; the simulator gets the values of gains.yaml it needs as
parameters). Above that rule, until they move to a package of their own:

- the tools that run the controllers with the plant (module simulations, bench, sweep) may also
  import bore_control: ``bore_sim.module_sim``, ``bore_sim.dyn_bench``, ``bore_sim.warm_kernels``,
  ``bore_sim.sim_bench``, ``bore_sim.bench``, ``bore_sim.sweep``, ``bore_sim.mission.study``,
  ``bore_sim.mission.acceptance``, ``bore_sim.mission.switch_effects``;
- the one-release alias of ``bore_bringup.bringup`` and the tools that run missions (in-process or
  as a graph) may also import bore_bringup: ``bore_sim.bringup``, ``bore_sim.bench``,
  ``bore_sim.sweep``, ``bore_sim.mission.acceptance``, ``bore_sim.mission.switch_effects``.
"""
