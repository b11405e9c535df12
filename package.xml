<?xml version="1.0"?>
<!-- The ROS 1 package of ginnet.cpp's grasp node (docs/ros.md): `grasp ros-node`, the nodelet
     grasp/GraspNodelet and launch/grasp.launch. The build is CMake (CMakeLists.txt), not catkin; a
     catkin workspace finds the package through this file (ROS_PACKAGE_PATH) and the nodelet library
     through CMAKE_PREFIX_PATH (the build folder, holding lib/libgrasp_nodelet.so). -->
<package format="2">
  <name>ginnet_grasp</name>
  <version>0.1.0</version>
  <description>GI-NNet grasp detection on RGB-D frames, planned to Baxter joint targets, as a ROS 1 node and nodelet.</description>
  <maintainer email="ginnet@example.invalid">ginnet.cpp</maintainer>
  <license>GPL-3.0-or-later</license>

  <buildtool_depend>cmake</buildtool_depend>
  <depend>roscpp</depend>
  <depend>sensor_msgs</depend>
  <depend>geometry_msgs</depend>
  <depend>std_msgs</depend>
  <depend>std_srvs</depend>
  <depend>diagnostic_msgs</depend>
  <depend>visualization_msgs</depend>
  <depend>tf2_ros</depend>
  <depend>tf2_msgs</depend>
  <depend>message_filters</depend>
  <depend>image_transport</depend>
  <depend>image_geometry</depend>
  <depend>cv_bridge</depend>
  <depend>nodelet</depend>
  <exec_depend>roslaunch</exec_depend>

  <export>
    <build_type>cmake</build_type>
    <nodelet plugin="${prefix}/nodelet_plugins.xml"/>
  </export>
</package>
