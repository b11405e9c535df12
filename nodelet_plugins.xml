<!-- The grasp node as a nodelet (src/rosnode/nodelet.cpp); pluginlib finds the library in
     $CMAKE_PREFIX_PATH/lib (the build folder's lib/). -->
<library path="lib/libgrasp_nodelet">
  <class name="ginnet_grasp/GraspNodelet" type="grasp::rosnode::GraspNodelet" base_class_type="nodelet::Nodelet">
    <description>GI-NNet grasp planning on synchronised colour, depth and camera_info; see docs/ros.md.</description>
  </class>
</library>
