# The standard tf2_msgs/TFMessage interface (a list of stamped transforms), generated into the
# venv by `make setup` only: the ROS 2 Jazzy wheels on PyPI do not include tf2_msgs. A normal
# ROS 2 install has the real package; this folder is not part of the colcon build.
geometry_msgs/TransformStamped[] transforms
