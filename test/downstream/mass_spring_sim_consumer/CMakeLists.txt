# A package that builds on mass_spring_sim the way a user's package does: the test
# test/install/test_downstream.py builds it in a fresh workspace over the install space alone. On
# purpose nothing but what catkin gives: no build type, no -march or other instruction-set flag, no
# warning flags; the core's headers and library must work as they are.
#
# It lies inside mass_spring_sim's own package directory, where no catkin workspace finds it:
# catkin (catkin_pkg), rospack and rospkg stop looking below a directory that has a package.xml,
# so the main workspace's crawl stops at the package above (the test checks it:
# main_workspace_ignores_it). Neither a CATKIN_IGNORE nor a renamed package.xml is needed.
cmake_minimum_required(VERSION 3.10)
project(mass_spring_sim_consumer)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

find_package(catkin REQUIRED COMPONENTS geometry_msgs mass_spring_sim roscpp)

catkin_package()

include_directories(${catkin_INCLUDE_DIRS})

# The core alone: a scene built in code, stepped, checked against closed forms (no master).
add_executable(free_fall src/free_fall.cpp)
target_link_libraries(free_fall ${catkin_LIBRARIES})

# The messages and services from C++, against a running mass_spring_node.
add_executable(service_client src/service_client.cpp)
target_link_libraries(service_client ${catkin_LIBRARIES})
add_dependencies(service_client ${catkin_EXPORTED_TARGETS})

# ... and from Python.
catkin_install_python(PROGRAMS scripts/service_client.py
  DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})

install(TARGETS free_fall service_client
  RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
