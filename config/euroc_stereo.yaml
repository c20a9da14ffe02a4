%YAML:1.0
# EuRoC MAV (ASL layout) as a stereo rig: cam0 (left) + cam1 (right) + imu0,
# e.g. `stagvio run ../shared/data/euroc-v1_01-micro --config config/euroc_stereo.yaml`.
# Calibration is the dataset's own: cam0 as in config/euroc.yaml, cam1's
# intrinsics in cam1_euroc.yaml, both extrinsics the T_BS of
# mav0/cam0/sensor.yaml and mav0/cam1/sensor.yaml. The body frame is imu0's
# (its T_BS is the identity), so T_BS is camera-to-IMU: body_T_cam0/1.
# Baseline |T_cam0_cam1 t| = 0.110 m. IMU noise and the stagvio section are
# config/euroc.yaml's; docs/datasets.md ("Stereo") says what the readers do.
num_of_cam: 2
model_type: PINHOLE
camera_name: cam0
image_width: 752
image_height: 480
distortion_parameters:
   k1: -0.28340811
   k2: 0.07395907
   p1: 0.00019359
   p2: 1.76187114e-05
projection_parameters:
   fx: 458.654
   fy: 457.296
   cx: 367.215
   cy: 248.375
cam1_calib: cam1_euroc.yaml
body_T_cam0: !!opencv-matrix
   rows: 4
   cols: 4
   dt: d
   data: [0.0148655429818, -0.999880929698, 0.00414029679422, -0.0216401454975,
          0.999557249008, 0.0149672133247, 0.025715529948, -0.064676986768,
         -0.0257744366974, 0.00375618835797, 0.999660727178, 0.00981073058949,
          0.0, 0.0, 0.0, 1.0]
body_T_cam1: !!opencv-matrix
   rows: 4
   cols: 4
   dt: d
   data: [0.0125552670891, -0.999755099723, 0.0182237714554, -0.0198435579556,
          0.999598781151, 0.0130119051815, 0.0251588363115, 0.0453689425024,
         -0.0253898008918, 0.0179005838253, 0.999517347078, 0.00786212447038,
          0.0, 0.0, 0.0, 1.0]
acc_n: 0.08
gyr_n: 0.004
acc_w: 0.00004
gyr_w: 2.0e-6
g_norm: 9.81007
td: 0.0
max_cnt: 150
min_dist: 30

stagvio:
  detector: { type: none }
  prompt_tracker: { type: adaptive_kalman }
  segmenter: { type: box }
  mask_refiner: { type: morphological }
  feature_tracker: { type: klt }
  redistributor: { type: anms }
  estimator:
    type: sliding_window
    # V1_01 stands on the ground with its rotors spinning up for the first
    # ~1.25 s (config/euroc.yaml).
    sliding_window:
      initialization: { alignment_samples: 150 }
  # The left-right matcher (frontend/stereo_matcher.hpp); its defaults.
  stereo: {}
