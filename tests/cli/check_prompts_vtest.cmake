# `stagvio prompts` on the first 100 frames of ../shared's vtest.avi with the
# shipped Yolo-Fastest config: the adaptive Kalman prompts jitter less and
# fragment less than the raw detections (docs/benchmarks.md, Table 5).
set(VIDEO "${SOURCE}/../shared/data/opencv-samples/vtest.avi")
set(WEIGHTS "${SOURCE}/../shared/models/yolo-fastest-1.1/yolo-fastest-1.1.weights")
if(NOT EXISTS "${VIDEO}" OR NOT EXISTS "${WEIGHTS}")
  message("SKIPPED: ${VIDEO} or ${WEIGHTS} not found (config/detect-yolo-fastest.yaml expects ../shared beside the source tree)")
  return()
endif()
file(MAKE_DIRECTORY "${OUT}")
execute_process(COMMAND "${STAGVIO}" prompts --config "${SOURCE}/config/detect-yolo-fastest.yaml" --video "${VIDEO}"
                --class-id 0 --max-frames 100 --json "${OUT}/prompts.json" --quiet
                RESULT_VARIABLE rc OUTPUT_VARIABLE stdout ERROR_VARIABLE stderr)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "stagvio prompts failed (rc ${rc}):\n${stdout}\n${stderr}")
endif()
file(READ "${OUT}/prompts.json" j)
string(JSON frames GET "${j}" frames)
string(JSON raw_j GET "${j}" variants raw center_jitter_px)
string(JSON kf_j GET "${j}" variants stabilized center_jitter_px)
string(JSON raw_t GET "${j}" variants raw tracks)
string(JSON kf_t GET "${j}" variants stabilized tracks)
string(JSON kf_gap GET "${j}" variants stabilized gap_coverage)
message("${stdout}")
# Measured on these 100 frames: jitter 5.34 vs 2.94 px, 113 chains vs 12 tracks, 30 % of the gaps bridged.
math(EXPR half_raw_tracks "${raw_t} / 2")
if(NOT frames EQUAL 100 OR NOT kf_j LESS raw_j OR NOT kf_t LESS half_raw_tracks OR NOT kf_gap GREATER 0.1)
  message(FATAL_ERROR "expected steadier, less fragmented prompts: frames ${frames}, jitter ${kf_j} vs ${raw_j} px, "
                      "tracks ${kf_t} vs ${raw_t}, gap coverage ${kf_gap}")
endif()
