<!-- A volumetric cube (paper Fig. 2) in rviz; same controls as cloth.launch.
     roslaunch mass_spring_sim cube.launch [rviz:=false] [publish_clock:=true] [scene:=...] -->
<launch>
  <arg name="scene" default="$(find mass_spring_sim)/config/cube.yaml"/>
  <arg name="rviz" default="true"/>
  <arg name="publish_clock" default="false"/>
  <arg name="real_time_factor" default="1.0"/>

  <include file="$(find mass_spring_sim)/launch/cloth.launch">
    <arg name="scene" value="$(arg scene)"/>
    <arg name="rviz" value="$(arg rviz)"/>
    <arg name="publish_clock" value="$(arg publish_clock)"/>
    <arg name="real_time_factor" value="$(arg real_time_factor)"/>
    <arg name="rviz_config" value="$(find mass_spring_sim)/config/cube.rviz"/>
  </include>
</launch>
