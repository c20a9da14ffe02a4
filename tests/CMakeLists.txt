include(GoogleTest)

add_executable(stagvio_tests
  support/test_paths.cpp
  unit/core/test_box_mask_imu.cpp
  unit/core/test_camera.cpp
  unit/core/test_so3_pose.cpp
  unit/core/test_time_status.cpp
  unit/dataset/test_euroc_dataset.cpp
  unit/dataset/test_replay.cpp
  unit/dataset/test_rosbag_dataset.cpp
  unit/detection/test_darknet_weights.cpp
  unit/detection/test_models.cpp
  unit/detection/test_shared_models.cpp
  unit/estimation/test_backend_v2.cpp
  unit/estimation/test_calibration.cpp
  unit/estimation/test_factors.cpp
  unit/estimation/test_imu_faults.cpp
  unit/estimation/test_initialization.cpp
  unit/estimation/test_initialization_options.cpp
  unit/estimation/test_closed_form_init.cpp
  unit/estimation/test_preintegration.cpp
  unit/estimation/test_recovery.cpp
  unit/estimation/test_sliding_window_components.cpp
  unit/estimation/test_sliding_window_problem.cpp
  unit/estimation/test_sliding_window_estimator.cpp
  unit/estimation/test_stereo_estimator.cpp
  unit/estimation/test_uncertainty.cpp
  unit/estimation/test_wheel_speed.cpp
  unit/eval/test_association.cpp
  unit/eval/test_metrics.cpp
  unit/eval/test_shared_references.cpp
  unit/eval/test_trajectory_io.cpp
  unit/frontend/test_affine_template.cpp
  unit/frontend/test_front_end.cpp
  unit/frontend/test_klt_appearance_check.cpp
  unit/frontend/test_klt_templates.cpp
  unit/frontend/test_stereo_matcher.cpp
  unit/pipeline/test_async_pipeline.cpp
  unit/pipeline/test_config.cpp
  unit/pipeline/test_config_stereo.cpp
  unit/pipeline/test_options_description.cpp
  unit/pipeline/test_default_stages.cpp
  unit/pipeline/test_pipeline.cpp
  unit/pipeline/test_stage_contracts.cpp
  unit/pipeline/test_stage_registry.cpp
  unit/pipeline/test_stereo_pipeline.cpp
  unit/segmentation/test_prompt_to_mask.cpp
  unit/segmentation/test_sam_like_segmenter.cpp
  unit/sim/test_sim.cpp
  unit/tracking/test_camera_motion.cpp
  unit/tracking/test_prompt_tracker_measured.cpp
  unit/tracking/test_hungarian.cpp
  unit/tracking/test_prompt_stability.cpp
  unit/tracking/test_prompt_tracker.cpp
  unit/tracking/test_prompt_tracker_quality.cpp
)
stagvio_target_defaults(stagvio_tests)
set_source_files_properties(support/test_paths.cpp PROPERTIES COMPILE_DEFINITIONS STAGVIO_TEST_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_link_libraries(stagvio_tests PRIVATE stagvio_internal
  opencv_imgproc opencv_imgcodecs opencv_videoio opencv_features2d opencv_video opencv_calib3d opencv_dnn GTest::gtest GTest::gtest_main)
# Tests include the shared fixtures (tests/support) and the internal headers
# under src/ (factors, solver helpers, decoders): internals are tested too.
target_include_directories(stagvio_tests PRIVATE ${PROJECT_SOURCE_DIR}/tests ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(stagvio_tests PRIVATE Ceres::ceres nlohmann_json::nlohmann_json)
# The bag tests write bags with rosbag::Bag; without ROS they report a skip.
# (Flags on that one source only, so the other tests compile as without ROS.)
if(STAGVIO_HAVE_ROSBAG)
  set_source_files_properties(unit/dataset/test_rosbag_dataset.cpp PROPERTIES
    COMPILE_DEFINITIONS STAGVIO_TEST_HAVE_ROSBAG=1 COMPILE_OPTIONS "${STAGVIO_ROSBAG_COMPILE_OPTIONS}")
  target_link_libraries(stagvio_tests PRIVATE ${STAGVIO_ROSBAG_LIBRARIES})
else()
  set_source_files_properties(unit/dataset/test_rosbag_dataset.cpp PROPERTIES COMPILE_DEFINITIONS STAGVIO_TEST_HAVE_ROSBAG=0)
endif()
# The threaded tests alone, for the ThreadSanitizer step of scripts/test.sh
# (cmake -DSTAGVIO_TSAN=ON, --target stagvio_threaded_tests); never in `all`.
add_executable(stagvio_threaded_tests EXCLUDE_FROM_ALL support/test_paths.cpp unit/pipeline/test_async_pipeline.cpp)
stagvio_target_defaults(stagvio_threaded_tests)
target_include_directories(stagvio_threaded_tests PRIVATE ${PROJECT_SOURCE_DIR}/tests ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(stagvio_threaded_tests PRIVATE stagvio_internal opencv_imgproc GTest::gtest GTest::gtest_main)

gtest_discover_tests(stagvio_tests
  PROPERTIES ENVIRONMENT "STAGVIO_SOURCE_DIR=${PROJECT_SOURCE_DIR}"
  DISCOVERY_TIMEOUT 60)

# The installed package is usable by a separate project through
# find_package(stagvio CONFIG REQUIRED). Not in sanitized builds: the
# consumer would need the sanitizer runtimes linked first.
if(NOT STAGVIO_SANITIZE)
add_test(NAME install.consumer_builds_against_installed_package
  COMMAND ${CMAKE_COMMAND}
    -DSTAGVIO_BINARY_DIR=${PROJECT_BINARY_DIR}
    -DCONSUMER_SOURCE_DIR=${CMAKE_CURRENT_SOURCE_DIR}/consumer
    -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/consumer_test
    -DCONFIG=$<CONFIG>
    -P ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run_consumer_test.cmake)
set_tests_properties(install.consumer_builds_against_installed_package PROPERTIES TIMEOUT 600)
endif()

# The shared libraries export the public API only (no internals, no
# template instantiations of other libraries): cmake/stagvio.map.
if(BUILD_SHARED_LIBS AND NOT STAGVIO_SANITIZE AND NOT STAGVIO_TSAN)
  find_program(STAGVIO_PYTHON3_EXPORTS python3 PATHS /usr/bin NO_DEFAULT_PATH)
  add_test(NAME install.exports_only_the_public_api
    COMMAND ${STAGVIO_PYTHON3_EXPORTS} ${CMAKE_CURRENT_SOURCE_DIR}/install/check_exports.py ${PROJECT_SOURCE_DIR}/include
      $<TARGET_FILE:stagvio> $<TARGET_FILE:stagvio_eval> $<TARGET_FILE:stagvio_dataset> $<TARGET_FILE:stagvio_sim>)
endif()

if(STAGVIO_BUILD_CLI)
  add_test(NAME cli.version COMMAND stagvio_cli --version)
  set_tests_properties(cli.version PROPERTIES PASS_REGULAR_EXPRESSION "^stagvio ${PROJECT_VERSION}")
  add_test(NAME cli.demo_runs_every_stage COMMAND stagvio_cli demo --frames 15 --quiet)
  set_tests_properties(cli.demo_runs_every_stage PROPERTIES
    PASS_REGULAR_EXPRESSION "summary: frames=15 .*images accepted=15 rejected=0 failed=0")
  add_test(NAME cli.demo_with_shipped_config COMMAND stagvio_cli demo --frames 5 --quiet
    --config ${PROJECT_SOURCE_DIR}/config/euroc.yaml)
  set_tests_properties(cli.demo_with_shipped_config PROPERTIES PASS_REGULAR_EXPRESSION "summary: frames=5 ")
  add_test(NAME cli.bad_config_is_a_clear_error COMMAND stagvio_cli demo --config ${CMAKE_CURRENT_SOURCE_DIR}/data/bad_config.yaml)
  set_tests_properties(cli.bad_config_is_a_clear_error PROPERTIES
    PASS_REGULAR_EXPRESSION "error: .*bad_config.yaml: key 'stagvio.segmenter.box.margin': unknown key")
  # stagvio config: the key listing, the docs table generated from it, --check.
  add_test(NAME cli.config_defaults_lists_every_key COMMAND stagvio_cli config --defaults)
  set_tests_properties(cli.config_defaults_lists_every_key PROPERTIES PASS_REGULAR_EXPRESSION
    "stagvio.feature_tracker.klt.window_size: 21  # int; .*stagvio.segmenter.sam_like.seed: 0 .*stagvio.estimator.sliding_window.initialization.closed_form.confirmations: 3 ")
  add_test(NAME cli.config_doc_table_is_generated COMMAND ${CMAKE_COMMAND} -DSTAGVIO=$<TARGET_FILE:stagvio_cli>
    -DDOC=${PROJECT_SOURCE_DIR}/docs/configuration.md -P ${CMAKE_CURRENT_SOURCE_DIR}/cli/check_config_doc.cmake)
  set(CONFIG_DATA ${CMAKE_CURRENT_SOURCE_DIR}/data/config)
  add_test(NAME cli.config_check_accepts_a_valid_file COMMAND stagvio_cli config --check ${CONFIG_DATA}/good.yaml)
  set_tests_properties(cli.config_check_accepts_a_valid_file PROPERTIES PASS_REGULAR_EXPRESSION "good.yaml: ok")
  add_test(NAME cli.config_check_names_a_bad_value COMMAND stagvio_cli config --check ${CONFIG_DATA}/bad_value.yaml)
  set_tests_properties(cli.config_check_names_a_bad_value PROPERTIES WILL_FAIL TRUE)
  add_test(NAME cli.config_check_bad_value_message COMMAND stagvio_cli config --check ${CONFIG_DATA}/bad_value.yaml)
  set_tests_properties(cli.config_check_bad_value_message PROPERTIES PASS_REGULAR_EXPRESSION
    "bad_value.yaml: key 'stagvio.feature_tracker.klt.max_pyramid_level': must be in \\[0, 8\\], got -1")
  add_test(NAME cli.config_check_warns_of_a_vins_typo COMMAND stagvio_cli config --check ${CONFIG_DATA}/vins_typo.yaml)
  set_tests_properties(cli.config_check_warns_of_a_vins_typo PROPERTIES PASS_REGULAR_EXPRESSION
    "warning: unknown key 'F_treshold' ignored; did you mean 'F_threshold'[?](.|\n)*ok \\(with the warnings above\\)")
  add_test(NAME cli.config_check_suggests_the_known_key COMMAND stagvio_cli config --check ${CONFIG_DATA}/typo.yaml)
  set_tests_properties(cli.config_check_suggests_the_known_key PROPERTIES PASS_REGULAR_EXPRESSION
    "key 'stagvio.feature_tracker.klt.window_sise': unknown key \\(did you mean 'window_size'\\?\\)")
  add_test(NAME cli.config_check_names_the_replacement_of_a_legacy_key COMMAND stagvio_cli config --check
    ${CONFIG_DATA}/legacy.yaml)
  set_tests_properties(cli.config_check_names_the_replacement_of_a_legacy_key PROPERTIES PASS_REGULAR_EXPRESSION
    "key 'stagvio.estimator.sliding_window.stationary_init': removed; use 'initialization: { mode: external }'")
  set(EVAL_DATA ${CMAKE_CURRENT_SOURCE_DIR}/data/eval)
  add_test(NAME cli.eval_constant_offset COMMAND stagvio_cli eval --gt ${EVAL_DATA}/gt.txt
    --est ${EVAL_DATA}/est_offset.csv --align none --cr-ate-threshold 0.6)
  set_tests_properties(cli.eval_constant_offset PROPERTIES PASS_REGULAR_EXPRESSION
    "est_offset.*matched +31.*ATE RMSE \\[m\\] +0\\.5000.*ATE std \\[m\\] +0\\.0000.*correct rate CR \\[%\\] +99\\.93")
  add_test(NAME cli.eval_se3_removes_offset_and_writes_outputs COMMAND stagvio_cli eval --gt ${EVAL_DATA}/gt.txt
    --est ${EVAL_DATA}/est_offset.csv --est ${EVAL_DATA}/gt.txt --align se3
    --json ${CMAKE_CURRENT_BINARY_DIR}/eval_out/result.json --markdown ${CMAKE_CURRENT_BINARY_DIR}/eval_out/result.md
    --plot ${CMAKE_CURRENT_BINARY_DIR}/eval_out)
  set_tests_properties(cli.eval_se3_removes_offset_and_writes_outputs PROPERTIES PASS_REGULAR_EXPRESSION
    "est_offset +gt.*ATE RMSE \\[m\\] +0\\.0000 +0\\.0000.*stagvio eval: 2 estimate")
  add_test(NAME cli.eval_malformed_file_names_the_line COMMAND stagvio_cli eval --gt ${EVAL_DATA}/gt.txt
    --est ${EVAL_DATA}/malformed.txt)
  set_tests_properties(cli.eval_malformed_file_names_the_line PROPERTIES PASS_REGULAR_EXPRESSION
    "stagvio: error: .*malformed.txt:3: expected 8 fields")
  add_test(NAME cli.eval_bad_alignment_is_an_error COMMAND stagvio_cli eval --gt ${EVAL_DATA}/gt.txt
    --est ${EVAL_DATA}/gt.txt --align affine)
  set_tests_properties(cli.eval_bad_alignment_is_an_error PROPERTIES PASS_REGULAR_EXPRESSION
    "stagvio: error: --align: unknown method 'affine'")
  add_test(NAME cli.sim_writes_a_sequence COMMAND stagvio_cli sim --env night --level high --duration 0.5
    --width 188 --height 120 --seed 4 --quiet --out ${CMAKE_CURRENT_BINARY_DIR}/cli_sim)
  set_tests_properties(cli.sim_writes_a_sequence PROPERTIES
    PASS_REGULAR_EXPRESSION "wrote .*cli_sim: env=night level=high seed=4 frames=11 imu=101")
  add_test(NAME cli.sim_rejects_unknown_level COMMAND stagvio_cli sim --level extreme --out ${CMAKE_CURRENT_BINARY_DIR}/x)
  set_tests_properties(cli.sim_rejects_unknown_level PROPERTIES PASS_REGULAR_EXPRESSION "--level must be none, low, mid or high")
  add_test(NAME cli.sim_still_start_needs_a_launch COMMAND stagvio_cli sim --still 2 --out ${CMAKE_CURRENT_BINARY_DIR}/x)
  set_tests_properties(cli.sim_still_start_needs_a_launch PROPERTIES
    PASS_REGULAR_EXPRESSION "TrajectoryOptions.launch_s: must be > 0 s when still_s > 0")
  # stagvio run end to end on a tiny simulated sequence (the fixture writes it).
  # The drive must stay byte-identical to the simulator before `--motion` (tests/cli/check_sim_bytes.cmake).
  add_test(NAME cli.sim_drive_is_byte_identical COMMAND ${CMAKE_COMMAND} -DSTAGVIO=$<TARGET_FILE:stagvio_cli>
    "-DARGS=--env day --level high --seed 3 --duration 1.5 --width 160 --height 100"
    -DOUT=${CMAKE_CURRENT_BINARY_DIR}/sim_bytes_a -DEXPECTED=de18e269ab81cd4e5a151e4971c0cb09
    -P ${CMAKE_CURRENT_SOURCE_DIR}/cli/check_sim_bytes.cmake)
  add_test(NAME cli.sim_drive_still_start_is_byte_identical COMMAND ${CMAKE_COMMAND} -DSTAGVIO=$<TARGET_FILE:stagvio_cli>
    "-DARGS=--motion drive --env night --level mid --seed 5 --still 0.5 --launch 1 --duration 1.5 --width 160 --height 100"
    -DOUT=${CMAKE_CURRENT_BINARY_DIR}/sim_bytes_b -DEXPECTED=fe8c0d198846245e55e349b6e89c2831
    -P ${CMAKE_CURRENT_SOURCE_DIR}/cli/check_sim_bytes.cmake)
  add_test(NAME cli.sim_flight_writes_a_sequence COMMAND stagvio_cli sim --motion flight --env day --level high
    --duration 0.5 --width 188 --height 120 --seed 4 --quiet --out ${CMAKE_CURRENT_BINARY_DIR}/cli_sim_flight)
  set_tests_properties(cli.sim_flight_writes_a_sequence PROPERTIES
    PASS_REGULAR_EXPRESSION "wrote .*cli_sim_flight: env=day level=high seed=4 frames=11 .*motion=flight")
  add_test(NAME cli.sim_rejects_unknown_scenario COMMAND stagvio_cli sim --scenario close_pass,stampede
    --out ${CMAKE_CURRENT_BINARY_DIR}/x)
  set_tests_properties(cli.sim_rejects_unknown_scenario PROPERTIES
    PASS_REGULAR_EXPRESSION "--scenario must be close_pass, departure, follow or cross_traffic \\(got 'stampede'\\)")
  add_test(NAME cli.sim_writes_a_scenario COMMAND stagvio_cli sim --motion flight --level none --scenario close_pass
    --duration 9 --no-images --seed 4 --quiet --out ${CMAKE_CURRENT_BINARY_DIR}/cli_sim_scenario)
  set_tests_properties(cli.sim_writes_a_scenario PROPERTIES
    PASS_REGULAR_EXPRESSION "level=none scenario=close_pass seed=4 .* dynamic_fraction mean=0\\.[0-9]*[1-9]")
  add_test(NAME cli.sim_scenario_without_event_is_an_error COMMAND stagvio_cli sim --scenario departure --duration 6
    --no-images --quiet --out ${CMAKE_CURRENT_BINARY_DIR}/cli_sim_scenario_short)
  set_tests_properties(cli.sim_scenario_without_event_is_an_error PROPERTIES
    PASS_REGULAR_EXPRESSION "scenario departure: the trajectory has no event time")
  add_test(NAME cli.sim_rejects_unknown_motion COMMAND stagvio_cli sim --motion hover --out ${CMAKE_CURRENT_BINARY_DIR}/x)
  set_tests_properties(cli.sim_rejects_unknown_motion PROPERTIES PASS_REGULAR_EXPRESSION "--motion must be drive or flight")
  add_test(NAME cli.sim_stereo_writes_cam1 COMMAND stagvio_cli sim --stereo --stereo-baseline 0.2 --level high
    --duration 0.5 --width 188 --height 120 --seed 4 --quiet --out ${CMAKE_CURRENT_BINARY_DIR}/cli_sim_stereo)
  set_tests_properties(cli.sim_stereo_writes_cam1 PROPERTIES
    PASS_REGULAR_EXPRESSION "wrote .*cli_sim_stereo: env=day level=high seed=4 frames=11 .* stereo=0.200")
  set_tests_properties(cli.sim_stereo_writes_cam1 PROPERTIES FIXTURES_SETUP cli_sim_stereo)
  # stagvio run on it: a stereo rig, every frame paired, the matcher's share and time printed.
  add_test(NAME cli.run_stereo_reports_the_matcher COMMAND stagvio_cli run ${CMAKE_CURRENT_BINARY_DIR}/cli_sim_stereo
    --out ${CMAKE_CURRENT_BINARY_DIR}/cli_run_stereo)
  set_tests_properties(cli.run_stereo_reports_the_matcher PROPERTIES FIXTURES_REQUIRED cli_sim_stereo
    PASS_REGULAR_EXPRESSION "stereo: 11 frames with a cam1 image.*stereo: [1-9][0-9.]*% of the features matched in cam1 over 11 frames, matcher [0-9.]+ ms/frame")
  add_test(NAME cli.sim_stereo_baseline_needs_stereo COMMAND stagvio_cli sim --stereo-baseline 0.2
    --out ${CMAKE_CURRENT_BINARY_DIR}/x)
  set_tests_properties(cli.sim_stereo_baseline_needs_stereo PROPERTIES
    PASS_REGULAR_EXPRESSION "--stereo-baseline requires --stereo")
  add_test(NAME cli.sim_rejects_bad_stereo_baseline COMMAND stagvio_cli sim --stereo --stereo-baseline 3
    --out ${CMAKE_CURRENT_BINARY_DIR}/x)
  set_tests_properties(cli.sim_rejects_bad_stereo_baseline PROPERTIES
    PASS_REGULAR_EXPRESSION "SimulationOptions.stereo_baseline_m: must be in \\(0, 2\\] m")
  # The benchmark suite's quick mode (one Table 1 cell, 6 s at 376x240, four modes and stag on the stereo rig):
  # sim, run, eval, rows, reducer.
  # Debian's python3 (python3-matplotlib for the plots), not a pyenv shim.
  find_program(STAGVIO_PYTHON3 python3 PATHS /usr/bin NO_DEFAULT_PATH)
  find_program(STAGVIO_PYTHON3 python3)
  if(STAGVIO_PYTHON3)
    add_test(NAME bench.quick_suite_runs_and_reduces COMMAND ${STAGVIO_PYTHON3}
      ${PROJECT_SOURCE_DIR}/scripts/benchmarks/bench.py --suite quick --stereo --fresh --jobs 2
      --stagvio $<TARGET_FILE:stagvio_cli> --out ${CMAKE_CURRENT_BINARY_DIR}/bench_quick)
    set_tests_properties(bench.quick_suite_runs_and_reduces PROPERTIES TIMEOUT 300
      PASS_REGULAR_EXPRESSION "bench: wrote .*benchmarks.md \\([57] rows, [1-5] with ATE\\)")
  endif()
  add_test(NAME cli.run_sim_fixture COMMAND stagvio_cli sim --env day --level high --duration 1.5 --width 376
    --height 240 --seed 5 --quiet --out ${CMAKE_CURRENT_BINARY_DIR}/run_seq)
  set_tests_properties(cli.run_sim_fixture PROPERTIES FIXTURES_SETUP run_seq)
  add_test(NAME cli.run_writes_every_output COMMAND ${CMAKE_COMMAND}
    -DSTAGVIO=$<TARGET_FILE:stagvio_cli> -DSEQ=${CMAKE_CURRENT_BINARY_DIR}/run_seq
    -DOUT=${CMAKE_CURRENT_BINARY_DIR}/run_out -P ${CMAKE_CURRENT_SOURCE_DIR}/cli/check_run.cmake)
  set_tests_properties(cli.run_writes_every_output PROPERTIES FIXTURES_REQUIRED run_seq)
  # A drive that starts from rest: stagvio run initializes without ground truth.
  add_test(NAME cli.run_still_start_fixture COMMAND stagvio_cli sim --env day --level mid --duration 7 --still 2
    --launch 2 --width 376 --height 240 --seed 3 --quiet --out ${CMAKE_CURRENT_BINARY_DIR}/run_still_seq)
  set_tests_properties(cli.run_still_start_fixture PROPERTIES FIXTURES_SETUP run_still_seq)
  add_test(NAME cli.run_still_start_initializes_without_gt COMMAND ${CMAKE_COMMAND}
    -DSTAGVIO=$<TARGET_FILE:stagvio_cli> -DSEQ=${CMAKE_CURRENT_BINARY_DIR}/run_still_seq
    -DOUT=${CMAKE_CURRENT_BINARY_DIR}/run_still_out -P ${CMAKE_CURRENT_SOURCE_DIR}/cli/check_run_still_start.cmake)
  set_tests_properties(cli.run_still_start_initializes_without_gt PROPERTIES FIXTURES_REQUIRED run_still_seq)
  # A drive moving from t = 0 with wheel speeds (docs/estimator.md, "Wheel speed").
  add_test(NAME cli.run_wheel_fixture COMMAND stagvio_cli sim --env day --level mid --duration 4 --wheel-sigma 0.05
    --width 376 --height 240 --seed 3 --quiet --out ${CMAKE_CURRENT_BINARY_DIR}/run_wheel_seq)
  set_tests_properties(cli.run_wheel_fixture PROPERTIES FIXTURES_SETUP run_wheel_seq)
  add_test(NAME cli.run_wheel_speeds_start_a_moving_drive COMMAND ${CMAKE_COMMAND}
    -DSTAGVIO=$<TARGET_FILE:stagvio_cli> -DSEQ=${CMAKE_CURRENT_BINARY_DIR}/run_wheel_seq
    -DOUT=${CMAKE_CURRENT_BINARY_DIR}/run_wheel_out -P ${CMAKE_CURRENT_SOURCE_DIR}/cli/check_run_wheel.cmake)
  set_tests_properties(cli.run_wheel_speeds_start_a_moving_drive PROPERTIES FIXTURES_REQUIRED run_wheel_seq)
  add_test(NAME cli.sim_wheel_on_a_flight_is_an_error COMMAND stagvio_cli sim --motion flight --wheel-sigma 0.05
    --out ${CMAKE_CURRENT_BINARY_DIR}/x)
  set_tests_properties(cli.sim_wheel_on_a_flight_is_an_error PROPERTIES PASS_REGULAR_EXPRESSION "wheel_speed_sigma_mps")
  if(STAGVIO_HAVE_ROSBAG)
    # The fixture sequence converted to a bag (tests/tools/euroc_to_bag.cpp):
    # the bag run must reproduce the folder run, oracle masks included.
    add_executable(stagvio_euroc_to_bag tools/euroc_to_bag.cpp)
    stagvio_target_defaults(stagvio_euroc_to_bag)
    target_include_directories(stagvio_euroc_to_bag SYSTEM PRIVATE ${STAGVIO_ROSBAG_INCLUDE_DIRS})
    target_include_directories(stagvio_euroc_to_bag PRIVATE ${PROJECT_SOURCE_DIR}/tests)  # support/ros_messages.hpp
    target_link_libraries(stagvio_euroc_to_bag PRIVATE stagvio::stagvio stagvio::dataset opencv_imgcodecs ${STAGVIO_ROSBAG_LIBRARIES})
    add_test(NAME cli.run_bag_fixture COMMAND stagvio_euroc_to_bag ${CMAKE_CURRENT_BINARY_DIR}/run_seq
      ${CMAKE_CURRENT_BINARY_DIR}/run_seq.bag)
    set_tests_properties(cli.run_bag_fixture PROPERTIES FIXTURES_REQUIRED run_seq FIXTURES_SETUP run_bag)
    add_test(NAME cli.run_bag_matches_folder_run COMMAND ${CMAKE_COMMAND}
      -DSTAGVIO=$<TARGET_FILE:stagvio_cli> -DSEQ=${CMAKE_CURRENT_BINARY_DIR}/run_seq
      -DBAG=${CMAKE_CURRENT_BINARY_DIR}/run_seq.bag -DOUT=${CMAKE_CURRENT_BINARY_DIR}/run_bag_out
      -P ${CMAKE_CURRENT_SOURCE_DIR}/cli/check_run_bag.cmake)
    set_tests_properties(cli.run_bag_matches_folder_run PROPERTIES FIXTURES_REQUIRED "run_seq;run_bag")
    # The same on a stereo rig: /cam1/image_raw in the bag, every frame paired on both inputs.
    add_test(NAME cli.run_stereo_bag_fixture COMMAND ${CMAKE_COMMAND} -E chdir ${CMAKE_CURRENT_BINARY_DIR} sh -c
      "$<TARGET_FILE:stagvio_cli> sim --stereo --env day --level high --duration 1.5 --width 376 --height 240 --seed 5 --quiet --out run_stereo_seq && $<TARGET_FILE:stagvio_euroc_to_bag> run_stereo_seq run_stereo_seq.bag")
    set_tests_properties(cli.run_stereo_bag_fixture PROPERTIES FIXTURES_SETUP run_stereo_bag
      PASS_REGULAR_EXPRESSION "wrote .*run_stereo_seq.bag: 31 frames \\(stereo\\)")
    add_test(NAME cli.run_stereo_bag_matches_folder_run COMMAND ${CMAKE_COMMAND}
      -DSTAGVIO=$<TARGET_FILE:stagvio_cli> -DSEQ=${CMAKE_CURRENT_BINARY_DIR}/run_stereo_seq
      -DBAG=${CMAKE_CURRENT_BINARY_DIR}/run_stereo_seq.bag -DOUT=${CMAKE_CURRENT_BINARY_DIR}/run_stereo_bag_out
      -DSTEREO=1 -P ${CMAKE_CURRENT_SOURCE_DIR}/cli/check_run_bag.cmake)
    set_tests_properties(cli.run_stereo_bag_matches_folder_run PROPERTIES FIXTURES_REQUIRED run_stereo_bag)
  else()
    add_test(NAME cli.run_bag_without_rosbag_support_is_a_clear_error COMMAND ${CMAKE_COMMAND}
      -DSTAGVIO=$<TARGET_FILE:stagvio_cli> -DOUT=${CMAKE_CURRENT_BINARY_DIR}/run_nobag
      -DCONFIG=${PROJECT_SOURCE_DIR}/config/viode.yaml -P ${CMAKE_CURRENT_SOURCE_DIR}/cli/check_run_nobag.cmake)
  endif()
  add_test(NAME cli.run_missing_dataset COMMAND stagvio_cli run /nonexistent/seq --out ${CMAKE_CURRENT_BINARY_DIR}/x)
  set_tests_properties(cli.run_missing_dataset PROPERTIES PASS_REGULAR_EXPRESSION "/nonexistent/seq")
  add_test(NAME cli.run_wrong_image_size COMMAND stagvio_cli run ${CMAKE_CURRENT_BINARY_DIR}/run_seq
    --config ${PROJECT_SOURCE_DIR}/config/euroc.yaml --out ${CMAKE_CURRENT_BINARY_DIR}/run_bad --quiet)
  set_tests_properties(cli.run_wrong_image_size PROPERTIES FIXTURES_REQUIRED run_seq
    PASS_REGULAR_EXPRESSION "error: frame .*png: InvalidArgument: image at t=.* is 376x240, the camera is 752x480")
  add_test(NAME cli.run_bad_mode COMMAND stagvio_cli run ${CMAKE_CURRENT_BINARY_DIR}/run_seq --mode fast
    --out ${CMAKE_CURRENT_BINARY_DIR}/run_bad2)
  set_tests_properties(cli.run_bad_mode PROPERTIES FIXTURES_REQUIRED run_seq
    PASS_REGULAR_EXPRESSION "--mode must be stag, no-stabilization, no-mask or baseline")
  set(DETECT_DATA ${CMAKE_CURRENT_SOURCE_DIR}/data/detect)
  add_test(NAME cli.detect_images_writes_replay_csv COMMAND stagvio_cli detect --config ${DETECT_DATA}/tiny_yolov8.yaml
    --images ${DETECT_DATA}/images --out ${CMAKE_CURRENT_BINARY_DIR}/detect_out/detections.csv)
  set_tests_properties(cli.detect_images_writes_replay_csv PROPERTIES PASS_REGULAR_EXPRESSION
    "wrote .*detections.csv: detector=onnx_yolo frames=3 detections=8 .*frames_with_detections=3 ")
  add_test(NAME cli.detect_missing_model_names_key_and_file COMMAND stagvio_cli detect
    --config ${DETECT_DATA}/missing_model.yaml --images ${DETECT_DATA}/images --out ${CMAKE_CURRENT_BINARY_DIR}/x.csv)
  set_tests_properties(cli.detect_missing_model_names_key_and_file PROPERTIES PASS_REGULAR_EXPRESSION
    "stagvio: error: .*missing_model.yaml: key 'stagvio.detector.onnx_yolo.model': .*no_such_model.onnx")
  add_test(NAME cli.detect_needs_an_input COMMAND stagvio_cli detect --config ${DETECT_DATA}/tiny_yolov8.yaml
    --out ${CMAKE_CURRENT_BINARY_DIR}/x.csv)
  set_tests_properties(cli.detect_needs_an_input PROPERTIES PASS_REGULAR_EXPRESSION
    "give exactly one of --video, --images, --dataset")
  # `stagvio prompts` (Table 5): the tiny detector's three frames (everywhere), then vtest.avi (../shared).
  add_test(NAME cli.prompts_images_writes_json COMMAND stagvio_cli prompts --config ${DETECT_DATA}/tiny_yolov8.yaml
    --images ${DETECT_DATA}/images --json ${CMAKE_CURRENT_BINARY_DIR}/prompts_out/prompts.json --quiet)
  set_tests_properties(cli.prompts_images_writes_json PROPERTIES PASS_REGULAR_EXPRESSION
    "stagvio prompts: 3 frames, .*raw .*stabilized .*stabilized_image_hint ")
  add_test(NAME cli.prompts_replay_with_other_stamps_is_an_error COMMAND stagvio_cli prompts
    --config ${DETECT_DATA}/tiny_yolov8.yaml --images ${DETECT_DATA}/images --detections ${DETECT_DATA}/other_stamps.csv)
  set_tests_properties(cli.prompts_replay_with_other_stamps_is_an_error PROPERTIES PASS_REGULAR_EXPRESSION "--detections: no frame stamp of the input matches")
  add_test(NAME cli.prompts_needs_an_input COMMAND stagvio_cli prompts --config ${DETECT_DATA}/tiny_yolov8.yaml)
  set_tests_properties(cli.prompts_needs_an_input PROPERTIES PASS_REGULAR_EXPRESSION
    "give exactly one of --video, --images, --dataset")
  add_test(NAME cli.prompts_vtest_stabilized_is_steadier COMMAND ${CMAKE_COMMAND} -DSTAGVIO=$<TARGET_FILE:stagvio_cli>
    -DSOURCE=${PROJECT_SOURCE_DIR} -DOUT=${CMAKE_CURRENT_BINARY_DIR}/prompts_vtest
    -P ${CMAKE_CURRENT_SOURCE_DIR}/cli/check_prompts_vtest.cmake)
  set_tests_properties(cli.prompts_vtest_stabilized_is_steadier PROPERTIES TIMEOUT 120 SKIP_REGULAR_EXPRESSION "SKIPPED:")
  add_test(NAME cli.unknown_subcommand_fails COMMAND stagvio_cli frobnicate)
  set_tests_properties(cli.unknown_subcommand_fails PROPERTIES WILL_FAIL TRUE)
  # The bad-input catalogue (docs/failure_behaviour.md): exit code, message
  # and untouched earlier outputs per row; inputs generated from a tiny sim.
  add_test(NAME robustness.bad_input_table COMMAND /usr/bin/python3
    ${CMAKE_CURRENT_SOURCE_DIR}/robustness/run_table.py --stagvio $<TARGET_FILE:stagvio_cli>
    --source ${PROJECT_SOURCE_DIR} --work ${CMAKE_CURRENT_BINARY_DIR}/robustness)
  set_tests_properties(robustness.bad_input_table PROPERTIES TIMEOUT 900)
endif()

if(STAGVIO_BUILD_EXAMPLES)
  add_test(NAME example.custom_detector COMMAND example_custom_detector)
  set_tests_properties(example.custom_detector PROPERTIES PASS_REGULAR_EXPRESSION "custom detector: [1-9][0-9]* detections")
  # The same host type selected and configured from a YAML file.
  add_test(NAME example.custom_detector_yaml
           COMMAND example_custom_detector ${PROJECT_SOURCE_DIR}/examples/custom_detector.yaml)
  set_tests_properties(example.custom_detector_yaml PROPERTIES
                       PASS_REGULAR_EXPRESSION "detector: bright_blob.*custom detector: [1-9][0-9]* detections")
endif()
