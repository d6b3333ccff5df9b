"""Tools that run the controllers with the plant, or start the bringup, over many missions or models:

- :mod:`~bore_tools.module_sim`, :mod:`~bore_tools.dyn_bench`: the paper's module simulations (AM, PM,
  EHM: bore_control's control laws on bore_sim's Euler-Lagrange models) and their benchmark;
- :mod:`~bore_tools.warm_kernels`: the numba kernels compiled into their cache (``scripts/setup.sh``);
- :mod:`~bore_tools.sim_bench`, :mod:`~bore_tools.bench`: how fast the simulator, the graph and the
  in-process mission run;
- :mod:`~bore_tools.sweep`: parameter studies on Dask, in-process or as graphs (one job per module);
- :mod:`~bore_tools.acceptance`, :mod:`~bore_tools.switch_effects`: the acceptance grid and the effect of
  each of gains.yaml's switches, from in-process missions.

The top of the dependency order. May import bore_msgs, bore_description, bore_common, bore_control,
bore_sim and bore_bringup (their public modules); none of them imports it.
"""
