<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>tf2_msgs</name>
  <version>0.36.0</version>
  <description>The TFMessage message of ROS 2 Jazzy's tf2_msgs (the /tf and /tf_static topics' type), built by mrnav's
    make setup only where no tf2_msgs is installed (the ROS 2 wheels on PyPI have none). A ROS 2 installation's own
    tf2_msgs takes its place; colcon skips this folder (COLCON_IGNORE).</description>
  <maintainer email="maintainers@mrnav.dev">mrnav maintainers</maintainer>
  <license>Apache-2.0</license>

  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>

  <depend>geometry_msgs</depend>

  <exec_depend>rosidl_default_runtime</exec_depend>
  <member_of_group>rosidl_interface_packages</member_of_group>

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
