"""Launch-less bringup of the bore propagator graph (``ros2 run bore_bringup bringup``).

- :mod:`~bore_bringup.names`: the node names (a leaf);
- :mod:`~bore_bringup.graph`: the graph as data (nodes, executables, parameters, connections);
- :mod:`~bore_bringup.options`: the mission options and their validation;
- :mod:`~bore_bringup.processes`, :mod:`~bore_bringup.shm`, :mod:`~bore_bringup.port_keeper`: node
  processes (executables, process groups, the ``Supervisor``) and Fast DDS's files and ports;
- :mod:`~bore_bringup.supervisor`: start the nodes, inject kills, restart a dead node;
- :mod:`~bore_bringup.runner`: the mission runner (start in order, watch, recover, stop);
- :mod:`~bore_bringup.report`: summary.json, the table, the figures and the video;
- :mod:`~bore_bringup.bringup`: the command line.

The top of the dependency order. May import bore_msgs, bore_description, bore_common, bore_control
and bore_sim (their public modules); none of them imports it (but ``bore_sim.bringup``, its alias,
and bore_sim's tools that start node processes, until they move above it).
"""
