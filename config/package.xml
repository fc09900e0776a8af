<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>exo_config</name>
  <version>0.1.0</version>
  <description>exo-stack configuration: node parameters (params/), the exoskeleton model (urdf/), YAML launch
    files (launch/) and CANopen device files (eds/). Installed to share/exo_config for $(find-pkg-share exo_config).</description>
  <maintainer email="maintainers@exo-stack.org">exo-stack maintainers</maintainer>
  <license>Apache-2.0</license>
  <buildtool_depend>ament_cmake</buildtool_depend>
  <exec_depend>exo_msgs</exec_depend>
  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
