<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>rotor_crack_monitor</name>
  <version>0.1.0</version>
  <description>
    Online crack detection for rotating machinery (after Kulesza and Sawicki 2011):
    FE rotor rig with a breathing crack, a bank of observers with auxiliary crack-indicator
    states and a localiser, as ROS 2 Jazzy Python nodes, with MCAP recording and replay.
  </description>
  <maintainer email="rotor-crack-monitor@example.invalid">rotor_crack_monitor developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <!--
    Not expressible as rosdep keys here, installed from PyPI (see requirements.txt):
    python-control (control), rosbags, mcap, mcap-ros2-support, npTDMS and pyuff (import-daq's
    TDMS and UFF 58 readers).
  -->

  <test_depend>ament_flake8</test_depend>
  <test_depend>ament_pep257</test_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
