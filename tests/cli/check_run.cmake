# Runs `stagvio run` in each mode on the fixture sequence and checks that it
# exits 0, writes every output and one TUM pose per tracked frame, and
# reports the ATE against the sequence's ground truth.
foreach(mode stag no-stabilization baseline)
  set(out "${OUT}/${mode}")
  file(REMOVE_RECURSE "${out}")
  execute_process(COMMAND "${STAGVIO}" run "${SEQ}" --out "${out}" --mode ${mode} --quiet --visualize "${out}/vis"
                          --init-from-gt
                  RESULT_VARIABLE rc OUTPUT_VARIABLE stdout ERROR_VARIABLE stderr)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "stagvio run --mode ${mode} failed (${rc}):\n${stdout}\n${stderr}")
  endif()
  foreach(f trajectory.tum diagnostics.csv summary.json)
    if(NOT EXISTS "${out}/${f}")
      message(FATAL_ERROR "--mode ${mode}: ${f} was not written")
    endif()
  endforeach()
  file(STRINGS "${out}/trajectory.tum" poses REGEX "^[0-9]")
  list(LENGTH poses n_poses)
  file(READ "${out}/summary.json" summary)
  string(REGEX MATCH "\"frames_tracked\": ([0-9]+)" _ "${summary}")
  if(n_poses LESS 25)  # 31 frames; the estimator starts from the ground truth
    message(FATAL_ERROR "--mode ${mode}: only ${n_poses} poses tracked")
  endif()
  if(NOT stdout MATCHES "ATE \\(posyaw-aligned\\) RMSE")
    message(FATAL_ERROR "--mode ${mode}: no ATE line in the output:\n${stdout}")
  endif()
  # 1.5 s of a highly dynamic drive started from the ground truth: the ATE
  # stays at centimetres (measured 0.04 m); 0.3 m means the chain is broken.
  string(REGEX MATCH "\"ate_rmse_m\": ([0-9.]+)" _ "${summary}")
  if(NOT CMAKE_MATCH_1 OR CMAKE_MATCH_1 GREATER 0.3)
    message(FATAL_ERROR "--mode ${mode}: ATE RMSE ${CMAKE_MATCH_1} m (expected < 0.3 m)")
  endif()
  string(REGEX MATCH "\"frames_tracked\": ([0-9]+)" _ "${summary}")  # (the MATCHES above reset CMAKE_MATCH_1)
  if(NOT CMAKE_MATCH_1 EQUAL n_poses)
    message(FATAL_ERROR "--mode ${mode}: ${n_poses} poses in trajectory.tum but frames_tracked ${CMAKE_MATCH_1}")
  endif()
  file(STRINGS "${out}/diagnostics.csv" rows)
  list(LENGTH rows n_rows)
  if(NOT n_rows EQUAL 32)  # header + 31 frames
    message(FATAL_ERROR "--mode ${mode}: diagnostics.csv has ${n_rows} lines, expected 32")
  endif()
  file(GLOB pngs "${out}/vis/*.png")
  list(LENGTH pngs n_png)
  if(NOT n_png EQUAL 31)
    message(FATAL_ERROR "--mode ${mode}: ${n_png} overlay images, expected 31")
  endif()
  message(STATUS "--mode ${mode}: ${stdout}")
endforeach()
