<?xml version="1.0"?>
<package format="3">
  <name>control_msgs</name>
  <version>6.0.0</version>
  <description>
    FollowJointTrajectory and the tolerances it takes, as control_msgs 6.x (ROS 2 Kilted)
    defines them: the part of control_msgs the regrasp cell's ROS 2 face serves, written
    for the cell so a ROS 2 machine without control_msgs can build it.
  </description>
  <maintainer email="cell@example.com">regrasp cell</maintainer>
  <license>MIT OR Apache-2.0</license>
  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>
  <depend>action_msgs</depend>
  <depend>builtin_interfaces</depend>
  <depend>geometry_msgs</depend>
  <depend>std_msgs</depend>
  <depend>trajectory_msgs</depend>
  <exec_depend>rosidl_default_runtime</exec_depend>
  <member_of_group>rosidl_interface_packages</member_of_group>
  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
