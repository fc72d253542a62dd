# ROS layer: translation only (parameters and commands in, messages out). Included by
# CMakeLists.txt after catkin_package(), once the core target mass_spring_core exists.

# ros::package::getPath (the default scene, package:// paths) lives in roslib.
find_package(roslib REQUIRED)
set(MSS_ROS_INCLUDE_DIRS ${catkin_INCLUDE_DIRS} ${roslib_INCLUDE_DIRS})
set(MSS_ROS_LIBRARIES ${catkin_LIBRARIES} ${roslib_LIBRARIES})

add_library(mass_spring_ros
  src/ros/conversions.cpp
  src/ros/drag_geometry.cpp
  src/ros/file_access.cpp
  src/ros/interaction.cpp
  src/ros/markers.cpp
  src/ros/node.cpp
  src/ros/node_replay.cpp
  src/ros/node_services.cpp
  src/ros/obstacle_markers.cpp
  src/ros/output_thread.cpp
  src/ros/params.cpp
  src/ros/shutdown.cpp
  src/ros/state_message.cpp
  src/ros/tuning.cpp)
# The ROS layer's headers are its own (src/ros), not installed: a package that builds on ours uses
# the core's (include/mass_spring_sim/core) and the messages.
target_include_directories(mass_spring_ros PUBLIC include src/ros)
target_include_directories(mass_spring_ros SYSTEM PRIVATE ${MSS_ROS_INCLUDE_DIRS})
target_link_libraries(mass_spring_ros PUBLIC mass_spring_core ${MSS_ROS_LIBRARIES})
target_compile_options(mass_spring_ros PRIVATE ${MSS_WARNINGS})
add_dependencies(mass_spring_ros ${${PROJECT_NAME}_EXPORTED_TARGETS} ${catkin_EXPORTED_TARGETS})

add_executable(mass_spring_node src/nodes/mass_spring_node.cpp)
target_include_directories(mass_spring_node SYSTEM PRIVATE ${MSS_ROS_INCLUDE_DIRS})
target_link_libraries(mass_spring_node mass_spring_ros)
target_compile_options(mass_spring_node PRIVATE ${MSS_WARNINGS})
add_dependencies(mass_spring_node ${${PROJECT_NAME}_EXPORTED_TARGETS} ${catkin_EXPORTED_TARGETS})

install(TARGETS mass_spring_node mass_spring_ros
  ARCHIVE DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
