<?xml version="1.0"?>
<package format="3">
  <name>mass_spring_sim</name>
  <version>0.1.0</version>
  <description>
    Mass-spring simulator of deformable bodies (cloth, ropes, volumetric cubes) integrated with the
    explicit central-difference method, with a ROS-free physics core, a batch runner and a ROS node
    that publishes rviz markers and takes dragging, pinning and cutting commands.
  </description>
  <maintainer email="maintainers@mass-spring-sim.org">mass_spring_sim maintainers</maintainer>
  <license>BSD-3-Clause</license>

  <buildtool_depend>catkin</buildtool_depend>

  <depend>eigen</depend>
  <depend>yaml-cpp</depend>
  <depend>roscpp</depend>
  <depend>roslib</depend>
  <depend>std_msgs</depend>
  <depend>std_srvs</depend>
  <depend>geometry_msgs</depend>
  <depend>visualization_msgs</depend>
  <depend>interactive_markers</depend>
  <depend>tf2</depend>
  <depend>tf2_ros</depend>
  <depend>diagnostic_updater</depend>
  <depend>diagnostic_msgs</depend>
  <depend>dynamic_reconfigure</depend>
  <depend>rosbag</depend>
  <build_depend>message_generation</build_depend>
  <exec_depend>message_runtime</exec_depend>

  <!-- The benchmarks only (cmake/bench.cmake), which are left out when these are missing: needed
       when MASS_SPRING_SIM_BENCHMARKS=ON is asked of rosdep. -->
  <build_depend condition="$MASS_SPRING_SIM_BENCHMARKS == ON">benchmark</build_depend>
  <build_depend condition="$MASS_SPRING_SIM_BENCHMARKS == ON">bullet</build_depend>

  <test_depend>rosunit</test_depend>
  <test_depend>roslaunch</test_depend>
  <test_depend>rospy</test_depend>
  <test_depend>tf2_msgs</test_depend>
  <test_depend>rosgraph_msgs</test_depend>
  <exec_depend>rviz</exec_depend>
  <!-- mass_spring_sweep: YAML always, Dask's distributed for its scheduler option -->
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-distributed</exec_depend>
  <test_depend>rostest</test_depend>
  <test_depend>gtest</test_depend>
</package>
