"""Running a mission: the launch-less bringup of the graph (``ros2 run bore_bringup bringup``) and
the in-process loop (``python -m bore_bringup.inprocess``), with what both share.

- :mod:`~bore_bringup.names`: the node names (a leaf);
- :mod:`~bore_bringup.graph`: the graph as data (nodes, executables, parameters, connections);
- :mod:`~bore_bringup.options`: the mission options and their validation;
- :mod:`~bore_bringup.config_files`: the run's effective robot, gains and plant files, the file options;
- :mod:`~bore_bringup.feasibility`: what the soil's cutting law rules out before anything starts;
- :mod:`~bore_bringup.inprocess`: the mission in one process, without middleware (the same cores);
- :mod:`~bore_bringup.summary`: the mission's figures from its record (summary.json, the table);
- :mod:`~bore_bringup.processes`, :mod:`~bore_bringup.shm`, :mod:`~bore_bringup.port_keeper`: node
  processes (executables, process groups, the ``Supervisor``) and Fast DDS's files and ports;
- :mod:`~bore_bringup.supervisor`: start the nodes, inject kills, restart a dead node;
- :mod:`~bore_bringup.runner`: the mission runner (start in order, watch, recover, stop);
- :mod:`~bore_bringup.report`: summary.json, the table, the figures and the video;
- :mod:`~bore_bringup.bringup`: the command line.

Above both sides, below bore_tools. May import bore_msgs, bore_description, bore_common, bore_control
and bore_sim (their public modules); none of them imports it.
"""
