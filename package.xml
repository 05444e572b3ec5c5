<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>interaction_segmenter</name>
  <version>0.1.0</version>
  <description>
    Live and offline analysis of human manipulation demonstrations: pair-wise
    interaction phases (CRF), geometric constraints and assembly order, gestalt
    action segmentation (CLM) and variance-based controller selection with
    stiffness setpoints for Cartesian impedance controllers.
  </description>
  <maintainer email="interaction-segmenter@example.com">interaction_segmenter developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>interaction_segmenter_msgs</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>tf2_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <exec_depend>python3-sklearn</exec_depend>
  <!-- rosbags, backports.zstd (rosbags' own dependency, also used for results.mcap),
       dtaidistance, hmmlearn, threadpoolctl, numba, c3d, pympi-ling and foxglove-sdk are
       installed with pip (see README): no rosdep key, or (numba) none of the version we test.
       The list they come from is pyproject.toml's; test/test_dependencies.py checks that this
       file agrees. -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
