"""A small ``ros2`` command line for ROS 2 Jazzy installed from PyPI wheels (which have no ros2cli).

Written for this project; it mirrors the options and output format of ros2cli for the verbs the
project uses (run, topic, node, interface, service, pkg). It is only installed when a real ros2cli
is not importable.
"""
