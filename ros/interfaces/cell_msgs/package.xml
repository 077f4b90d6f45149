<?xml version="1.0"?>
<package format="3">
  <name>cell_msgs</name>
  <version>0.1.0</version>
  <description>
    The regrasp cell's own ROS 2 interfaces: the MovePart action (a task of the cell: move a
    part from one table pose to another), the world state the cell publishes, and the
    operator's commands as a service.
  </description>
  <maintainer email="cell@example.com">regrasp cell</maintainer>
  <license>MIT OR Apache-2.0</license>
  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>
  <depend>action_msgs</depend>
  <depend>builtin_interfaces</depend>
  <depend>geometry_msgs</depend>
  <exec_depend>rosidl_default_runtime</exec_depend>
  <member_of_group>rosidl_interface_packages</member_of_group>
  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
