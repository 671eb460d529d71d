<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>movingmass_ros</name>
  <version>0.2.0</version>
  <description>Active vibration control of a simply supported beam under moving masses: simulated plant,
    laser sensor driver, modal state estimator, scheduled time-varying LQR controller, light-gate
    velocity detector, shaker driver, MCAP recorder, bag replay and reports.</description>
  <maintainer email="movingmass@example.com">movingmass_ros developers</maintainer>
  <license>Apache-2.0</license>

  <buildtool_depend>ament_python</buildtool_depend>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>movingmass_interfaces</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-serial</exec_depend>
  <!-- rosbags, mcap, mcap-ros2-support and foxglove-sdk have no rosdep key: setup.py declares them
       (install_requires) and requirements/python.txt pins them; on a rig: pip install -r requirements/python.txt -->

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-pytest-timeout</test_depend>
  <!-- python-control and websockets (test only, no rosdep key): setup.py extras_require["test"], requirements/test.txt -->

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
