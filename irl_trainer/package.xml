<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>irl_trainer</name>
  <version>0.1.0</version>
  <description>Deep inverse RL from rosbag2 MCAP demonstrations: bag I/O, recorder_node, data loader, features, reward network, IRL-RL loop, trainer_node, metrics and reports.</description>
  <maintainer email="swarm-irl@example.org">swarm-irl developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>epuck_sim</exec_depend>
  <exec_depend>policy_node</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-torch</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
