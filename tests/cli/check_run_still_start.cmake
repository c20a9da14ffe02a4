# Runs `stagvio run` WITHOUT --init-from-gt on a simulated drive that starts
# from rest (`stagvio sim --still 2 --launch 2`) and checks that the pipeline
# initializes by itself, early, and tracks with a bounded ATE.
file(REMOVE_RECURSE "${OUT}")
execute_process(COMMAND "${STAGVIO}" run "${SEQ}" --out "${OUT}" --quiet
                RESULT_VARIABLE rc OUTPUT_VARIABLE stdout ERROR_VARIABLE stderr)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "stagvio run failed (${rc}):\n${stdout}\n${stderr}")
endif()
if(NOT stdout MATCHES "initialized \\(stationary\\)")
  message(FATAL_ERROR "no still-start initialization:\n${stdout}")
endif()
file(READ "${OUT}/summary.json" summary)
# 2 s at rest: the still start needs its IMU samples (1 s at 200 Hz, measured
# 1.0 s); later than the end of the rest means it did not use the still start.
string(REGEX MATCH "\"init_time_s\": ([0-9.]+)" _ "${summary}")
if(NOT CMAKE_MATCH_1 OR CMAKE_MATCH_1 GREATER 2.0)
  message(FATAL_ERROR "initialized after ${CMAKE_MATCH_1} s (expected <= 2 s, during the rest):\n${summary}")
endif()
string(REGEX MATCH "\"segments\": ([0-9]+)" _ "${summary}")
if(NOT CMAKE_MATCH_1 EQUAL 1)
  message(FATAL_ERROR "${CMAKE_MATCH_1} segments, expected 1:\n${summary}")
endif()
# About 16 m driven after the rest; measured 0.13 m RMSE (0.09-0.39 m over
# other seeds and levels). 0.6 m means the metric scale or the chain broke.
string(REGEX MATCH "\"ate_rmse_m\": ([0-9.]+)" _ "${summary}")
if(NOT CMAKE_MATCH_1 OR CMAKE_MATCH_1 GREATER 0.6)
  message(FATAL_ERROR "ATE RMSE ${CMAKE_MATCH_1} m (expected < 0.6 m):\n${stdout}")
endif()
message(STATUS "${stdout}")
