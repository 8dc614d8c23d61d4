<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>ringpack_msgs</name>
  <version>0.1.0</version>
  <description>Messages of the ringpack piston ring-pack co-simulation node: engine-cycle inputs (cylinder pressure, piston kinematics) and the model's outputs (ring states, region pressures, gas flows and blowby, oil flows, flank profiles, ring forces on the piston). SI units throughout (REP-103).</description>
  <maintainer email="dev@ringpack.invalid">ringpack dev</maintainer>
  <license>Apache-2.0</license>

  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>

  <depend>std_msgs</depend>
  <depend>builtin_interfaces</depend>

  <exec_depend>rosidl_default_runtime</exec_depend>

  <member_of_group>rosidl_interface_packages</member_of_group>

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
