cmake_minimum_required(VERSION 3.12)
project(tams_pour)

find_package(catkin REQUIRED COMPONENTS
  message_generation std_msgs geometry_msgs actionlib_msgs trajectory_msgs control_msgs
  sensor_msgs visualization_msgs)

catkin_python_setup()

add_message_files(FILES PoseStampedArray.msg Trajectory.msg LiquidState.msg ServeOrder.msg
  ServeRow.msg)
add_service_files(FILES GripperControl.srv Smooth.srv Pour.srv PourHumanly.srv GetMotion.srv
  SetLiquid.srv)
add_action_files(FILES ShowTrajectory.action PourAmount.action Serve.action)
generate_messages(DEPENDENCIES std_msgs geometry_msgs actionlib_msgs)

catkin_package(CATKIN_DEPENDS message_runtime std_msgs geometry_msgs actionlib_msgs
  trajectory_msgs control_msgs sensor_msgs visualization_msgs)

file(GLOB node_launchers CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/nodes/*)
catkin_install_python(PROGRAMS ${node_launchers}
  DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
# the package's data
foreach(share_dir config launch rviz urdf)
  install(DIRECTORY ${share_dir} DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})
endforeach()
# the page as it is served: its files, its modules and the three bundles index.html loads (not
# its tests, its lint configuration or the npm development packages)
install(FILES web/index.html web/style.css web/favicon.svg
  DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION}/web)
install(DIRECTORY web/js DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION}/web)
install(FILES web/node_modules/roslib/build/roslib.min.js
  DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION}/web/node_modules/roslib/build)
install(FILES web/node_modules/chart.js/dist/chart.umd.js
  DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION}/web/node_modules/chart.js/dist)
install(FILES web/node_modules/bootstrap/dist/css/bootstrap.min.css
  DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION}/web/node_modules/bootstrap/dist/css)

if(CATKIN_ENABLE_TESTING)
  find_package(rostest REQUIRED)
  file(GLOB rostest_files CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/test/*.test)
  foreach(rostest_file ${rostest_files})
    add_rostest(${rostest_file})
  endforeach()
endif()
