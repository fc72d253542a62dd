# Tests of the ROS layer. Included by CMakeLists.txt inside if(CATKIN_ENABLE_TESTING).
find_package(rostest REQUIRED)

# Without a master: marker building and parameter validation.
catkin_add_gtest(test_ros_layer test/ros/test_ros_layer.cpp)
if(TARGET test_ros_layer)
  target_include_directories(test_ros_layer SYSTEM PRIVATE ${MSS_ROS_INCLUDE_DIRS})
  target_link_libraries(test_ros_layer mass_spring_ros)
  target_compile_options(test_ros_layer PRIVATE ${MSS_WARNINGS})
endif()

# With a master and the node (rostest): every service, markers, interaction, rate, rosbag.
add_rostest(test/ros/services.test DEPENDENCIES mass_spring_node)
# ~load_scene: allowed directories (no escape by .. or symlinks) and size limits.
add_rostest(test/ros/scene_access.test DEPENDENCIES mass_spring_node)
add_rostest(test/ros/markers.test DEPENDENCIES mass_spring_node)
add_rostest(test/ros/interaction.test DEPENDENCIES mass_spring_node)
# ~drag_mode paper: the node nearest the camera's ray, moved to the pointer.
add_rostest(test/ros/paper_drag.test DEPENDENCIES mass_spring_node)
add_rostest(test/ros/state_hz.test DEPENDENCIES mass_spring_node)
# 30 s of recording (scripts/rosbag_soak.sh: 5 minutes).
add_rostest(test/ros/rosbag.test DEPENDENCIES mass_spring_node)
# 1 000 feedback messages per second for 30 s: real-time factor and memory.
add_rostest(test/ros/flood.test DEPENDENCIES mass_spring_node)
# Instability recovery, live integrator switch, reaction wrenches, tf-driven grasps/obstacles.
add_rostest(test/ros/recovery.test DEPENDENCIES mass_spring_node)
add_rostest(test/ros/integrator.test DEPENDENCIES mass_spring_node)
add_rostest(test/ros/reaction.test DEPENDENCIES mass_spring_node)
# The reactions at 1 kHz for a force-feedback loop (~reaction_rate) and their latency.
add_rostest(test/ros/haptic.test DEPENDENCIES mass_spring_node)
add_rostest(test/ros/tf_tools.test DEPENDENCIES mass_spring_node)
# Live tuning with dynamic_reconfigure (~tuning, ~tuning/<body>).
add_rostest(test/ros/tuning.test DEPENDENCIES mass_spring_node)
# SIGINT / SIGTERM in the middle of long outer steps: prompt clean exit, restart works.
add_rostest(test/ros/sigint.test DEPENDENCIES mass_spring_node)
# Exact record and replay (rosbag of ~events, ~replay), ~save_state / ~load_state.
add_rostest(test/ros/replay.test DEPENDENCIES mass_spring_node)

# Fuzz test of the node: random and malformed requests to every service and random
# interactive-marker feedback, with every published message checked for NaN/Inf (C++ for speed).
add_rostest_gtest(test_fuzz_node test/ros/fuzz_node.test test/ros/test_fuzz_node.cpp)
if(TARGET test_fuzz_node)
  target_include_directories(test_fuzz_node SYSTEM PRIVATE ${MSS_ROS_INCLUDE_DIRS})
  target_link_libraries(test_fuzz_node ${MSS_ROS_LIBRARIES})
  target_compile_options(test_fuzz_node PRIVATE ${MSS_WARNINGS})
  add_dependencies(test_fuzz_node ${${PROJECT_NAME}_EXPORTED_TARGETS} mass_spring_node)
endif()

# The shipped launch files resolve (packages, node types, args); rviz is not needed for that.
find_package(roslaunch REQUIRED)
roslaunch_add_file_check(launch/cloth.launch rviz:=false DEPENDENCIES mass_spring_node)
roslaunch_add_file_check(launch/cube.launch rviz:=false DEPENDENCIES mass_spring_node)
