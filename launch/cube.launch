<!-- A volumetric cube (paper Fig. 2) in rviz; same controls as cloth.launch.
     roslaunch mass_spring_sim cube.launch [rviz:=false] [publish_clock:=true] [scene:=...] -->
<launch>
  <arg name="scene" default="$(find mass_spring_sim)/config/cube.yaml"/>
  <arg name="rviz" default="true"/>
  <arg name="publish_clock" default="false"/>
  <arg name="real_time_factor" default="1.0"/>
  <arg name="rviz_config" default="$(find mass_spring_sim)/config/cube.rviz"/>
  <arg name="drag_mode" default="offset"/>
  <!-- config/cube.rviz: focal point (0, 0, 0.5), distance 2, yaw 5.2, pitch 0.45 -->
  <arg name="camera_xyz" default="0.8437 -1.5910 1.3699"/>

  <include file="$(find mass_spring_sim)/launch/cloth.launch">
    <arg name="scene" value="$(arg scene)"/>
    <arg name="rviz" value="$(arg rviz)"/>
    <arg name="publish_clock" value="$(arg publish_clock)"/>
    <arg name="real_time_factor" value="$(arg real_time_factor)"/>
    <arg name="rviz_config" value="$(arg rviz_config)"/>
    <arg name="drag_mode" value="$(arg drag_mode)"/>
    <arg name="camera_xyz" value="$(arg camera_xyz)"/>
  </include>
</launch>
