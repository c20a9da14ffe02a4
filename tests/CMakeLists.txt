include(GoogleTest)

add_executable(stagvio_tests
  unit/test_backend_estimator.cpp
  unit/test_backend_factors.cpp
  unit/test_backend_preintegration.cpp
  unit/test_box_mask_imu.cpp
  unit/test_camera.cpp
  unit/test_config.cpp
  unit/test_default_stages.cpp
  unit/test_eval_io.cpp
  unit/test_eval_metrics.cpp
  unit/test_eval_shared.cpp
  unit/test_pipeline.cpp
  unit/test_sim.cpp
  unit/test_so3_pose.cpp
  unit/test_stage_contracts.cpp
  unit/test_time_status.cpp
)
stagvio_target_defaults(stagvio_tests)
target_link_libraries(stagvio_tests PRIVATE stagvio::stagvio GTest::gtest GTest::gtest_main)
# The back-end tests use the private, header-only Ceres adapters (src/backend).
target_include_directories(stagvio_tests PRIVATE ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(stagvio_tests PRIVATE Ceres::ceres)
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
  add_test(NAME cli.unknown_subcommand_fails COMMAND stagvio_cli frobnicate)
  set_tests_properties(cli.unknown_subcommand_fails PROPERTIES WILL_FAIL TRUE)
endif()

if(STAGVIO_BUILD_EXAMPLES)
  add_test(NAME example.custom_detector COMMAND example_custom_detector)
  set_tests_properties(example.custom_detector PROPERTIES PASS_REGULAR_EXPRESSION "custom detector: [1-9][0-9]* detections")
endif()
