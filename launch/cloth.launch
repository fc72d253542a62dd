<!-- The paper's hanging cloth in rviz: drag it with the Interact tool, right-click for
     Pin here / Unpin / Cut here / Release.
     roslaunch mass_spring_sim cloth.launch [rviz:=false] [publish_clock:=true] [scene:=...]
     [drag_mode:=paper]: the paper's drag (README, "Parameters"); it needs where rviz's camera
     is, which rviz does not publish: the frame rviz_camera at camera_xyz, the position of the
     shipped config's orbit view (focal point + distance * (cos yaw cos pitch, sin yaw cos pitch,
     sin pitch)). Orbiting the view in rviz leaves it behind: keep the view, or set camera_xyz. -->
<launch>
  <arg name="scene" default="$(find mass_spring_sim)/config/cloth.yaml"/>
  <arg name="rviz" default="true"/>
  <arg name="publish_clock" default="false"/>
  <arg name="real_time_factor" default="1.0"/>
  <arg name="rviz_config" default="$(find mass_spring_sim)/config/cloth.rviz"/>
  <arg name="drag_mode" default="offset"/>
  <!-- config/cloth.rviz: focal point (0.5, 0.5, 0.6), distance 3, yaw 5.2, pitch 0.45 -->
  <arg name="camera_xyz" default="1.7656 -1.8865 1.9049"/>

  <!-- With a simulated clock every node (rviz too) follows the simulator's /clock. -->
  <param name="use_sim_time" value="$(arg publish_clock)"/>

  <node pkg="mass_spring_sim" type="mass_spring_node" name="mass_spring_node" output="screen"
        required="true">
    <param name="scene" value="$(arg scene)"/>
    <param name="publish_clock" value="$(arg publish_clock)"/>
    <param name="real_time_factor" value="$(arg real_time_factor)"/>
    <param name="drag_mode" value="$(arg drag_mode)"/>
  </node>

  <node if="$(eval drag_mode == 'paper')" pkg="tf2_ros" type="static_transform_publisher"
        name="rviz_camera_tf" args="$(arg camera_xyz) 0 0 0 world rviz_camera"/>

  <node if="$(arg rviz)" pkg="rviz" type="rviz" name="rviz" args="-d $(arg rviz_config)"/>
</launch>
