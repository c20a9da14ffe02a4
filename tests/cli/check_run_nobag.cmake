# Without ROS bag support, `stagvio run X.bag` fails with a message saying how to get it.
file(MAKE_DIRECTORY "${OUT}")
file(WRITE "${OUT}/x.bag" "not a bag")
execute_process(COMMAND "${STAGVIO}" run "${OUT}/x.bag" --config "${CONFIG}" --out "${OUT}/o" --quiet
                RESULT_VARIABLE rc OUTPUT_VARIABLE stdout ERROR_VARIABLE stderr)
if(rc EQUAL 0 OR NOT stderr MATCHES "x.bag: this stagvio was built without ROS 1 bag support.*STAGVIO_WITH_ROSBAG")
  message(FATAL_ERROR "expected a clear error (rc ${rc}):\n${stdout}\n${stderr}")
endif()
