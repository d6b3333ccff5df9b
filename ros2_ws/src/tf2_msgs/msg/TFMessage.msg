# Transforms of a tf tree (the published ROS 2 tf2_msgs interface, written out for the PyPI-wheel install).
geometry_msgs/TransformStamped[] transforms
