<?xml version="1.0"?>
<package format="3">
  <name>mass_spring_sim_consumer</name>
  <version>0.1.0</version>
  <description>
    Builds on mass_spring_sim as a user's package would: it links the core, builds a scene in code
    and steps it, and uses the messages and services from C++ and Python. Built and run by
    test/install/test_downstream.py against the install space only.
  </description>
  <maintainer email="maintainers@mass-spring-sim.org">mass_spring_sim maintainers</maintainer>
  <license>BSD-3-Clause</license>

  <buildtool_depend>catkin</buildtool_depend>

  <!-- Nothing is exported (catkin_package() without CATKIN_DEPENDS): build and run only. -->
  <build_depend>geometry_msgs</build_depend>
  <build_depend>mass_spring_sim</build_depend>
  <build_depend>roscpp</build_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>mass_spring_sim</exec_depend>
  <exec_depend>roscpp</exec_depend>
  <exec_depend>rospy</exec_depend>
  <test_depend>rostest</test_depend>  <!-- test/clients.test, run by test_downstream.py -->
</package>
