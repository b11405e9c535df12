<!-- The grasp node beside a RealSense (realsense2_camera rs_camera.launch align_depth:=true): colour,
     aligned depth and camera_info synchronised, the camera pose from tf, outputs under /grasp.
     roslaunch ginnet_grasp grasp.launch checkpoint:=W.safetensors robot:=$(pwd)/configs/robots/baxter_left.yaml
     As a nodelet in the camera driver's manager (zero-copy images): nodelet:=true manager:=camera/realsense2_camera_manager
     docs/ros.md lists every parameter. -->
<launch>
  <arg name="checkpoint"/>
  <arg name="robot"/>
  <arg name="camera_ns" default="camera"/>   <!-- the RealSense driver's namespace -->
  <arg name="camera" default=""/>           <!-- a camera YAML, for bags without camera_info or tf -->
  <arg name="command" default="none"/>      <!-- none | pregrasp | grasp -->
  <arg name="rate" default="0"/>
  <arg name="threshold" default="0.2"/>
  <arg name="crop" default="tiles"/>
  <arg name="transport" default="raw"/>     <!-- raw | compressed -->
  <arg name="stale_after_s" default="2.0"/>
  <arg name="nodelet" default="false"/>
  <arg name="manager" default="$(arg camera_ns)/realsense2_camera_manager"/>
  <arg name="grasp_binary" default="grasp"/>  <!-- the `grasp` executable, found in the package (build/lib/ginnet_grasp) -->

  <group ns="grasp_node">
    <rosparam subst_value="true">
      checkpoint: $(arg checkpoint)
      robot: $(arg robot)
      camera: "$(arg camera)"
      command: $(arg command)
      rate: $(arg rate)
      threshold: $(arg threshold)
      crop: $(arg crop)
      transport: $(arg transport)
      stale_after_s: $(arg stale_after_s)
      slop_s: 0.015
      queue_size: 5
      tf_timeout_s: 0.2
      joint_margin_rad: 0.02
    </rosparam>
  </group>

  <node unless="$(arg nodelet)" name="grasp_node" pkg="ginnet_grasp" type="$(arg grasp_binary)" args="ros-node" output="screen">
    <remap from="camera/color/image_raw" to="$(arg camera_ns)/color/image_raw"/>
    <remap from="camera/color/camera_info" to="$(arg camera_ns)/color/camera_info"/>
    <remap from="camera/aligned_depth_to_color/image_raw" to="$(arg camera_ns)/aligned_depth_to_color/image_raw"/>
  </node>

  <node if="$(arg nodelet)" name="grasp_node" pkg="nodelet" type="nodelet" args="load ginnet_grasp/GraspNodelet $(arg manager)" output="screen">
    <remap from="camera/color/image_raw" to="$(arg camera_ns)/color/image_raw"/>
    <remap from="camera/color/camera_info" to="$(arg camera_ns)/color/camera_info"/>
    <remap from="camera/aligned_depth_to_color/image_raw" to="$(arg camera_ns)/aligned_depth_to_color/image_raw"/>
  </node>
</launch>
