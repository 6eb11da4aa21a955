<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>glider_mission</name>
  <version>0.1.0</version>
  <description>The mission engine that composes scenario, ocean, plant, controllers, comms and leader election with the ROS system's step semantics; the comms channel node; run records; the launcher of the distributed system and the mission command lines.</description>
  <maintainer email="maintainers@glider-formation-dmpc.invalid">Glider formation DMPC maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>glider_bag</exec_depend>
  <exec_depend>glider_dmpc</exec_depend>
  <exec_depend>glider_leader</exec_depend>
  <exec_depend>glider_metrics</exec_depend>
  <exec_depend>glider_msgs</exec_depend>
  <exec_depend>glider_plant</exec_depend>
  <exec_depend>glider_ros</exec_depend>
  <exec_depend>ocean_env</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <!-- numpy, scipy, osqp, gsw, pyyaml come pinned from requirements.txt (pip), not from rosdep. -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
