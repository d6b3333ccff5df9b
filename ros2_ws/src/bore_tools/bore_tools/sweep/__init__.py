"""``sweep``: a parameter study of missions on Dask distributed, with a table and figures at the end.

``ros2 run bore_tools sweep STUDY.yaml --out DIR`` expands the study (:mod:`bore_tools.study`),
refuses bad input before anything runs (exit 2), and sends every unfinished point to Dask: a
``LocalCluster`` on 127.0.0.1 with one single-threaded worker process per core by default, or an
existing cluster with ``--scheduler tcp://HOST:8786``. A point is the in-process mission
(:func:`bore_bringup.inprocess.run_mission`, no middleware) or, with ``--mode graph``, the
whole ROS graph through ``bringup`` on a ROS domain of its own.

Layout of DIR:

- ``points/<key>/``: one folder per point, ``<key>`` a hash of its effective configuration.
  ``point.json`` (swept values), ``config/robot.yaml``, ``gains.yaml`` and ``plant.yaml`` (the
  effective files), then ``summary.json`` when the point ran, or ``error.json`` when it raised or timed out;
  ``bag/`` with ``--bags`` (graph mode).
- ``results.csv`` (and ``results.parquet`` when pyarrow imports): one row per finished point of
  the study, rebuilt from the point folders after every sweep, so a row is never written twice.
- ``<figure>_vs_<key>.png``: each chosen figure against each swept key.
- ``sweep.log``: one line per point result the client recorded (which worker, how long).

Loss-free: the client alone writes a point's result, once, when its task's result arrives, and
always to a temporary file renamed into place; a rerun skips the points with a result. A worker
killed in the middle of a point loses only that attempt: Dask runs the task again on another
worker, and the client records whichever attempt finishes.

One module per job: :mod:`~bore_tools.sweep.study` (the study file and its design points),
:mod:`~bore_tools.sweep.runner` (one point on a worker, in-process or as a graph),
:mod:`~bore_tools.sweep.cluster` (the Dask client: submit, collect, a lost engine),
:mod:`~bore_tools.sweep.results` (the point folders, results.csv), :mod:`~bore_tools.sweep.plots` (the
figures) and :mod:`~bore_tools.sweep.cli` (the command line).
"""
