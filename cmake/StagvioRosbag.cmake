# ROS 1 bag support (RosbagDataset), from Debian's librosbag-storage-dev,
# libsensor-msgs-dev, libgeometry-msgs-dev and libnav-msgs-dev.
#
# Found by hand (find_path / find_library) rather than find_package(
# rosbag_storage): that catkin config runs a Python step through the first
# python3 on PATH, which fails on machines whose python3 is not Debian's
# ("No module named 'ament_package'"). Everything is linked PRIVATE into
# libstagvio and no ROS type reaches a public header, so the installed
# package never needs ROS.
#
# Sets STAGVIO_ROSBAG_FOUND, STAGVIO_ROSBAG_INCLUDE_DIRS, STAGVIO_ROSBAG_LIBRARIES,
# STAGVIO_ROSBAG_COMPILE_OPTIONS (-isystem flags for the few sources that
# include ROS headers, so every other source compiles exactly as without ROS)
# and STAGVIO_ROSBAG_MISSING (what was not found).

set(STAGVIO_ROSBAG_MISSING "")
set(STAGVIO_ROSBAG_INCLUDE_DIRS "")
set(STAGVIO_ROSBAG_LIBRARIES "")

# Headers: rosbag/bag.h pulls pluginlib, class_loader, rcutils, rcpputils and
# ament_index_cpp, which Debian installs one folder deeper (ROS 2 layout).
foreach(spec
    "rosbag/bag.h;"
    "sensor_msgs/Image.h;"
    "geometry_msgs/PoseStamped.h;"
    "nav_msgs/Odometry.h;"
    "ros/serialization.h;"
    "console_bridge/console.h;"
    "pluginlib/class_loader.hpp;pluginlib"
    "class_loader/class_loader.hpp;class_loader"
    "rcutils/types.h;rcutils"
    "rcpputils/filesystem_helper.hpp;rcpputils"
    "ament_index_cpp/get_package_prefix.hpp;ament_index_cpp")
  list(GET spec 0 header)
  list(LENGTH spec n)
  set(suffix "")
  if(n GREATER 1)
    list(GET spec 1 suffix)
  endif()
  string(MAKE_C_IDENTIFIER "STAGVIO_ROS_INC_${header}" var)
  find_path(${var} NAMES ${header} PATH_SUFFIXES ${suffix})
  mark_as_advanced(${var})
  if(${var})
    list(APPEND STAGVIO_ROSBAG_INCLUDE_DIRS "${${var}}")
  else()
    list(APPEND STAGVIO_ROSBAG_MISSING "${header}")
  endif()
endforeach()
list(REMOVE_DUPLICATES STAGVIO_ROSBAG_INCLUDE_DIRS)
set(STAGVIO_ROSBAG_COMPILE_OPTIONS "")
foreach(dir ${STAGVIO_ROSBAG_INCLUDE_DIRS})
  # Never the compiler's own dirs (-isystem /usr/include breaks #include_next).
  if(NOT dir IN_LIST CMAKE_CXX_IMPLICIT_INCLUDE_DIRECTORIES)
    list(APPEND STAGVIO_ROSBAG_COMPILE_OPTIONS -isystem "${dir}")
  endif()
endforeach()

foreach(lib rosbag_storage roscpp_serialization rostime cpp_common console_bridge)
  string(MAKE_C_IDENTIFIER "STAGVIO_ROS_LIB_${lib}" var)
  find_library(${var} NAMES ${lib})
  mark_as_advanced(${var})
  if(${var})
    list(APPEND STAGVIO_ROSBAG_LIBRARIES "${${var}}")
  else()
    list(APPEND STAGVIO_ROSBAG_MISSING "lib${lib}")
  endif()
endforeach()

if(STAGVIO_ROSBAG_MISSING STREQUAL "")
  set(STAGVIO_ROSBAG_FOUND TRUE)
else()
  set(STAGVIO_ROSBAG_FOUND FALSE)
endif()
