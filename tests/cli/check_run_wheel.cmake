# Runs `stagvio run` on a simulated drive moving from t = 0 that carries
# wheel speeds (`stagvio sim --wheel-sigma`), with and without them
# (--no-wheel): with them the run feeds every sample, initializes within
# 3 s and gives frames speed factors; without them it says it ignored them.
file(REMOVE_RECURSE "${OUT}")
execute_process(COMMAND "${STAGVIO}" run "${SEQ}" --out "${OUT}/wheel" --quiet
                RESULT_VARIABLE rc OUTPUT_VARIABLE stdout ERROR_VARIABLE stderr)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "stagvio run failed (${rc}):\n${stdout}\n${stderr}")
endif()
if(NOT stdout MATCHES "wheel speeds: [0-9]+ samples fed, 0 rejected, [1-9][0-9]* frames with a speed factor")
  message(FATAL_ERROR "wheel speeds not fed or not used:\n${stdout}\n${stderr}")
endif()
file(READ "${OUT}/wheel/summary.json" summary)
string(REGEX MATCH "\"init_time_s\": ([0-9.]+)" _ "${summary}")
if("${CMAKE_MATCH_1}" STREQUAL "" OR CMAKE_MATCH_1 GREATER 3.0)
  message(FATAL_ERROR "initialized after '${CMAKE_MATCH_1}' s (expected <= 3 s with wheel speeds):\n${stdout}")
endif()
string(REGEX MATCH "\"wheel_speed_frames\": ([0-9]+)" _ "${summary}")
if(NOT CMAKE_MATCH_1 GREATER 0)
  message(FATAL_ERROR "no frame got a wheel-speed factor:\n${summary}")
endif()
execute_process(COMMAND "${STAGVIO}" run "${SEQ}" --out "${OUT}/nowheel" --no-wheel --quiet
                RESULT_VARIABLE rc OUTPUT_VARIABLE stdout2 ERROR_VARIABLE stderr2)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "stagvio run --no-wheel failed (${rc}):\n${stdout2}\n${stderr2}")
endif()
if(NOT stdout2 MATCHES "wheel speeds of the dataset ignored \\(--no-wheel\\)")
  message(FATAL_ERROR "--no-wheel did not say it ignored the wheel speeds:\n${stdout2}")
endif()
file(READ "${OUT}/nowheel/summary.json" summary2)
if(NOT summary2 MATCHES "\"wheel_speed_samples\": 0,")
  message(FATAL_ERROR "--no-wheel still fed wheel speeds:\n${summary2}")
endif()
# --no-wheel is the run without wheel data: byte-identical to a copy of the
# sequence that has no mav0/wheel0.
file(COPY "${SEQ}/" DESTINATION "${OUT}/seq_nowheel" PATTERN "wheel0" EXCLUDE)
execute_process(COMMAND "${STAGVIO}" run "${OUT}/seq_nowheel" --out "${OUT}/plain" --quiet
                RESULT_VARIABLE rc OUTPUT_VARIABLE stdout3 ERROR_VARIABLE stderr3)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "stagvio run on the copy without wheel0 failed (${rc}):\n${stdout3}\n${stderr3}")
endif()
file(READ "${OUT}/nowheel/trajectory.tum" t_nowheel)
file(READ "${OUT}/plain/trajectory.tum" t_plain)
if(NOT t_nowheel STREQUAL t_plain)
  message(FATAL_ERROR "--no-wheel differs from the sequence without wheel speeds")
endif()
message(STATUS "${stdout}")
