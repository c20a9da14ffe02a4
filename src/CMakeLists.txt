# The stagvio library. Sources are listed explicitly (no globbing) so that
# adding a file is a visible change to the build.
add_library(stagvio
  adaptive_kalman_prompt_tracker.cpp
  anms_redistributor.cpp
  backend/factor.cpp
  backend/imu_factor.cpp
  backend/imu_preintegration.cpp
  backend/marginalization.cpp
  backend/reprojection_factor.cpp
  backend/sliding_window_estimator.cpp
  backend/visual_inertial_alignment.cpp
  backend/visual_inertial_initializer.cpp
  backend/visual_sfm.cpp
  binary_morphology.cpp
  box.cpp
  box_kalman_filter.cpp
  box_segmenter.cpp
  camera.cpp
  config.cpp
  darknet_yolo_detector.cpp
  dataset/dataset.cpp
  dataset/euroc_dataset.cpp
  detector.cpp
  diagnostics.cpp
  encoder_schedule.cpp
  estimator.cpp
  eval/alignment.cpp
  eval/association.cpp
  eval/evaluation.cpp
  eval/metrics.cpp
  eval/plot.cpp
  eval/report.cpp
  eval/trajectory_io.cpp
  feature_gating.cpp
  feature_metrics.cpp
  feature_redistributor.cpp
  feature_tracker.cpp
  grabcut_segmenter.cpp
  hungarian.cpp
  identity_mask_refiner.cpp
  imu.cpp
  internal/yolo_runner.cpp
  klt_feature_tracker.cpp
  mask.cpp
  mask_metrics.cpp
  mask_refiner.cpp
  morphological_mask_refiner.cpp
  onnx_yolo_detector.cpp
  oracle_segmenter.cpp
  passthrough_prompt_tracker.cpp
  pipeline.cpp
  prompt.cpp
  prompt_quality.cpp
  prompt_tracker.cpp
  replay_detector.cpp
  sam_onnx_segmenter.cpp
  segmenter.cpp
  sim/detector_model.cpp
  sim/imu_simulator.cpp
  sim/renderer.cpp
  sim/scene.cpp
  sim/simulation.cpp
  sim/trajectory.cpp
  stage_factory.cpp
  status.cpp
  strapdown_estimator.cpp
  vins_redistributor.cpp
  visualization.cpp
  yolo_decoding.cpp
)
add_library(stagvio::stagvio ALIAS stagvio)

# The ROS 1 bag reader, or a stub that says how to get it. ROS stays PRIVATE,
# its headers reach only rosbag_dataset.cpp, as system headers (their
# warnings are not ours).
if(STAGVIO_HAVE_ROSBAG)
  target_sources(stagvio PRIVATE dataset/rosbag_dataset.cpp)
  set_source_files_properties(dataset/rosbag_dataset.cpp PROPERTIES COMPILE_OPTIONS "${STAGVIO_ROSBAG_COMPILE_OPTIONS}")
  target_link_libraries(stagvio PRIVATE ${STAGVIO_ROSBAG_LIBRARIES})
else()
  target_sources(stagvio PRIVATE dataset/rosbag_dataset_stub.cpp)
endif()

stagvio_target_defaults(stagvio)
set_target_properties(stagvio PROPERTIES
  VERSION ${PROJECT_VERSION}
  SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR}
  CXX_VISIBILITY_PRESET hidden
  VISIBILITY_INLINES_HIDDEN ON
  EXPORT_NAME stagvio)

generate_export_header(stagvio
  BASE_NAME STAGVIO
  EXPORT_FILE_NAME "${PROJECT_BINARY_DIR}/include/stagvio/export.hpp")
configure_file("${PROJECT_SOURCE_DIR}/cmake/version.hpp.in"
  "${PROJECT_BINARY_DIR}/include/stagvio/version.hpp" @ONLY)

target_include_directories(stagvio
  PUBLIC
    $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
    $<BUILD_INTERFACE:${PROJECT_BINARY_DIR}/include>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
  PRIVATE
    ${CMAKE_CURRENT_SOURCE_DIR})

target_link_libraries(stagvio
  PUBLIC
    Eigen3::Eigen
    opencv_core opencv_imgproc opencv_features2d opencv_video opencv_calib3d opencv_dnn
    opencv_imgcodecs opencv_videoio
  PRIVATE
    Ceres::ceres
    Threads::Threads)
