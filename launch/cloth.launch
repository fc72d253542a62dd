<!-- The paper's hanging cloth in rviz: drag it with the Interact tool, right-click for
     Pin here / Unpin / Cut here / Release.
     roslaunch mass_spring_sim cloth.launch [rviz:=false] [publish_clock:=true] [scene:=...] -->
<launch>
  <arg name="scene" default="$(find mass_spring_sim)/config/cloth.yaml"/>
  <arg name="rviz" default="true"/>
  <arg name="publish_clock" default="false"/>
  <arg name="real_time_factor" default="1.0"/>
  <arg name="rviz_config" default="$(find mass_spring_sim)/config/cloth.rviz"/>

  <!-- With a simulated clock every node (rviz too) follows the simulator's /clock. -->
  <param name="use_sim_time" value="$(arg publish_clock)"/>

  <node pkg="mass_spring_sim" type="mass_spring_node" name="mass_spring_node" output="screen"
        required="true">
    <param name="scene" value="$(arg scene)"/>
    <param name="publish_clock" value="$(arg publish_clock)"/>
    <param name="real_time_factor" value="$(arg real_time_factor)"/>
  </node>

  <node if="$(arg rviz)" pkg="rviz" type="rviz" name="rviz" args="-d $(arg rviz_config)"/>
</launch>
