%YAML:1.0
# EuRoC MAV cam1 (the right camera of the VI-Sensor), VINS camera-file keys:
# config/euroc_stereo.yaml's cam1_calib. The dataset's own calibration
# (mav0/cam1/sensor.yaml: intrinsics fu fv cu cv, radial-tangential distortion).
model_type: PINHOLE
camera_name: cam1
image_width: 752
image_height: 480
distortion_parameters:
   k1: -0.28368365
   k2: 0.07451284
   p1: -0.00010473
   p2: -3.55590700e-05
projection_parameters:
   fx: 457.587
   fy: 456.134
   cx: 379.999
   cy: 255.238
