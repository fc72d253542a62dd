<?xml version="1.0"?>
<package format="3">
  <name>mass_spring_sim_consumer</name>
  <version>0.1.0</version>
  <description>
    A package that builds on mass_spring_sim as a user's package would: it links the core, builds
    a scene in code and steps it, and uses the messages and services from C++ and Python.
    Built and run by test/install/test_downstream.py against the install space only.
  </description>
  <maintainer email="maintainers@mass-spring-sim.org">mass_spring_sim maintainers</maintainer>
  <license>BSD-3-Clause</license>

  <buildtool_depend>catkin</buildtool_depend>

  <depend>geometry_msgs</depend>
  <depend>mass_spring_sim</depend>
  <depend>roscpp</depend>
  <exec_depend>rospy</exec_depend>
</package>
