# The stagvio libraries. Sources are listed explicitly (no globbing) so that
# adding a file is a visible change to the build.
#
#   stagvio::stagvio  the stages (core, detection, tracking, segmentation,
#                     refinement, frontend, estimation) and the Pipeline
#   stagvio::dataset  EuRoC/ASL folders and ROS 1 bags (IDataset)
#   stagvio::eval     trajectory files, alignment, ATE/RPE/CR, reports, plots
#   stagvio::sim      the dynamic-scene simulator
#
# Only OpenCV's core module is public (cv::Mat is in the API); everything
# else a library needs of OpenCV, Ceres and ROS is private.
#
# Each library is compiled once, as an object library with hidden
# visibility: the installed libraries export only what the public headers
# mark STAGVIO_EXPORT (cmake/stagvio.map; tests/install/check_exports.py checks it).
# `stagvio_internal`, a static archive of the same objects, is what the
# tests and benchmarks link: they reach the internals under src/ too. It is
# never installed.

# The object library <name>_objects of one stagvio library: C++17, warnings,
# sanitizers, hidden visibility, position-independent (it also goes into a
# shared library).
function(stagvio_objects name)
  add_library(${name}_objects OBJECT ${ARGN})
  stagvio_target_defaults(${name}_objects)
  set_target_properties(${name}_objects PROPERTIES
    POSITION_INDEPENDENT_CODE ON
    CXX_VISIBILITY_PRESET hidden
    VISIBILITY_INLINES_HIDDEN ON)
  target_include_directories(${name}_objects
    PUBLIC
      ${PROJECT_SOURCE_DIR}/include
      ${PROJECT_BINARY_DIR}/include
    PRIVATE
      ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(${name}_objects PUBLIC Eigen3::Eigen opencv_core)
endfunction()

# The installed library <target> built from <target>_objects.
function(stagvio_library target export_name)
  add_library(${target} $<TARGET_OBJECTS:${target}_objects>)
  add_library(stagvio::${export_name} ALIAS ${target})
  stagvio_target_defaults(${target})
  set_target_properties(${target} PROPERTIES
    VERSION ${PROJECT_VERSION}
    SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR}
    CXX_VISIBILITY_PRESET hidden
    VISIBILITY_INLINES_HIDDEN ON
    EXPORT_NAME ${export_name})
  if(BUILD_SHARED_LIBS AND CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
    target_link_options(${target} PRIVATE "LINKER:--version-script=${PROJECT_SOURCE_DIR}/cmake/stagvio.map")
    set_property(TARGET ${target} APPEND PROPERTY LINK_DEPENDS "${PROJECT_SOURCE_DIR}/cmake/stagvio.map")
  endif()
  target_include_directories(${target}
    PUBLIC
      $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
      $<BUILD_INTERFACE:${PROJECT_BINARY_DIR}/include>
      $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
endfunction()

set(STAGVIO_CORE_PRIVATE_LIBS
  opencv_imgproc opencv_features2d opencv_video opencv_calib3d opencv_dnn opencv_imgcodecs
  Ceres::ceres Threads::Threads)

stagvio_objects(stagvio
  core/box.cpp
  core/camera.cpp
  core/imu.cpp
  core/wheel_speed.cpp
  core/mask.cpp
  core/prompt.cpp
  core/status.cpp
  detection/darknet_yolo_detector.cpp
  detection/detector.cpp
  detection/onnx_yolo_detector.cpp
  detection/replay_detector.cpp
  detection/yolo_decoding.cpp
  detection/yolo_runner.cpp
  tracking/adaptive_kalman_prompt_tracker.cpp
  tracking/box_kalman_filter.cpp
  tracking/camera_motion.cpp
  tracking/hungarian.cpp
  tracking/passthrough_prompt_tracker.cpp
  tracking/prompt_quality.cpp
  tracking/prompt_stability.cpp
  tracking/prompt_tracker.cpp
  segmentation/box_segmenter.cpp
  segmentation/encoder_schedule.cpp
  segmentation/grabcut_segmenter.cpp
  segmentation/mask_metrics.cpp
  segmentation/oracle_segmenter.cpp
  segmentation/sam_like_segmenter.cpp
  segmentation/sam_onnx_segmenter.cpp
  segmentation/segmenter.cpp
  refinement/binary_morphology.cpp
  refinement/identity_mask_refiner.cpp
  refinement/mask_refiner.cpp
  refinement/morphological_mask_refiner.cpp
  frontend/anms_redistributor.cpp
  frontend/feature_gating.cpp
  frontend/feature_metrics.cpp
  frontend/feature_redistributor.cpp
  frontend/feature_tracker.cpp
  frontend/klt/affine_template.cpp
  frontend/klt/appearance_check.cpp
  frontend/klt/template_refiner.cpp
  frontend/klt_feature_tracker.cpp
  frontend/stereo_matcher.cpp
  frontend/vins_redistributor.cpp
  estimation/estimator.cpp
  estimation/factor.cpp
  estimation/imu_factor.cpp
  estimation/wheel_speed_factor.cpp
  estimation/imu_preintegration.cpp
  estimation/init/closed_form_gate.cpp
  estimation/init/closed_form_initializer.cpp
  estimation/marginalization.cpp
  estimation/marginal_covariance.cpp
  estimation/reprojection_factor.cpp
  estimation/sliding_window/calibration.cpp
  estimation/sliding_window/health_monitor.cpp
  estimation/sliding_window/imu_propagator.cpp
  estimation/sliding_window/initializer.cpp
  estimation/sliding_window/keyframe_policy.cpp
  estimation/sliding_window/problem.cpp
  estimation/sliding_window/recovery.cpp
  estimation/sliding_window/triangulation.cpp
  estimation/sliding_window/uncertainty.cpp
  estimation/sliding_window/wheel_speed.cpp
  estimation/sliding_window/window.cpp
  estimation/triangulation.cpp
  estimation/sliding_window_estimator.cpp
  estimation/static_alignment.cpp
  estimation/strapdown_estimator.cpp
  estimation/visual_inertial_alignment.cpp
  estimation/visual_inertial_initializer.cpp
  estimation/visual_sfm.cpp
  pipeline/builtin_stages.cpp
  pipeline/config.cpp
  pipeline/diagnostics.cpp
  pipeline/options_description.cpp
  pipeline/options_reader.cpp
  pipeline/async_pipeline.cpp
  pipeline/pipeline.cpp
  pipeline/stage_factory.cpp
  pipeline/stage_registry.cpp
  pipeline/visualization.cpp
)
target_link_libraries(stagvio_objects PRIVATE ${STAGVIO_CORE_PRIVATE_LIBS})
stagvio_library(stagvio stagvio)
target_link_libraries(stagvio
  PUBLIC Eigen3::Eigen opencv_core
  PRIVATE ${STAGVIO_CORE_PRIVATE_LIBS})

generate_export_header(stagvio
  BASE_NAME STAGVIO
  EXPORT_FILE_NAME "${PROJECT_BINARY_DIR}/include/stagvio/export.hpp")
configure_file("${PROJECT_SOURCE_DIR}/cmake/version.hpp.in"
  "${PROJECT_BINARY_DIR}/include/stagvio/version.hpp" @ONLY)

stagvio_objects(stagvio_eval
  eval/alignment.cpp
  eval/association.cpp
  eval/evaluation.cpp
  eval/metrics.cpp
  eval/plot.cpp
  eval/report.cpp
  eval/trajectory_io.cpp
)
target_link_libraries(stagvio_eval_objects PRIVATE opencv_imgproc opencv_imgcodecs nlohmann_json::nlohmann_json)
stagvio_library(stagvio_eval eval)
target_link_libraries(stagvio_eval
  PUBLIC stagvio
  PRIVATE opencv_imgproc opencv_imgcodecs)

stagvio_objects(stagvio_dataset
  dataset/dataset.cpp
  dataset/euroc_dataset.cpp
  dataset/replay.cpp
)
target_link_libraries(stagvio_dataset_objects PRIVATE opencv_imgproc opencv_imgcodecs)
# The ROS 1 bag reader, or a stub that says how to get it. ROS stays PRIVATE,
# its headers reach only rosbag_dataset.cpp, as system headers (their
# warnings are not ours).
set(STAGVIO_DATASET_ROS_LIBS "")
if(STAGVIO_HAVE_ROSBAG)
  target_sources(stagvio_dataset_objects PRIVATE dataset/rosbag_dataset.cpp)
  set_source_files_properties(dataset/rosbag_dataset.cpp PROPERTIES COMPILE_OPTIONS "${STAGVIO_ROSBAG_COMPILE_OPTIONS}")
  set(STAGVIO_DATASET_ROS_LIBS ${STAGVIO_ROSBAG_LIBRARIES})
else()
  target_sources(stagvio_dataset_objects PRIVATE dataset/rosbag_dataset_stub.cpp)
endif()
stagvio_library(stagvio_dataset dataset)
target_link_libraries(stagvio_dataset
  PUBLIC stagvio stagvio_eval
  PRIVATE opencv_imgproc opencv_imgcodecs ${STAGVIO_DATASET_ROS_LIBS})

stagvio_objects(stagvio_sim
  sim/detector_model.cpp
  sim/imu_simulator.cpp
  sim/renderer.cpp
  sim/scene.cpp
  sim/simulation.cpp
  sim/trajectory.cpp
)
target_link_libraries(stagvio_sim_objects PRIVATE opencv_imgproc opencv_imgcodecs)
stagvio_library(stagvio_sim sim)
target_link_libraries(stagvio_sim
  PUBLIC stagvio
  PRIVATE opencv_imgproc opencv_imgcodecs)

# The four libraries share STAGVIO_EXPORT (export.hpp): on GCC/Clang it is
# default visibility, the same for building and using a library.

# Tests and benchmarks: every object of the four libraries in one static
# archive, with the internal headers (src/) on the include path.
add_library(stagvio_internal STATIC
  $<TARGET_OBJECTS:stagvio_objects> $<TARGET_OBJECTS:stagvio_eval_objects>
  $<TARGET_OBJECTS:stagvio_dataset_objects> $<TARGET_OBJECTS:stagvio_sim_objects>)
stagvio_target_defaults(stagvio_internal)
target_include_directories(stagvio_internal PUBLIC
  ${PROJECT_SOURCE_DIR}/include ${PROJECT_BINARY_DIR}/include ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(stagvio_internal PUBLIC Eigen3::Eigen opencv_core ${STAGVIO_CORE_PRIVATE_LIBS}
  ${STAGVIO_DATASET_ROS_LIBS})
