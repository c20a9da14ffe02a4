%YAML:1.0
# `stagvio detect` CLI test: the committed tiny YOLOv8-layout model (tests/models).
image_width: 64
image_height: 64
stagvio:
  detector:
    type: onnx_yolo
    onnx_yolo:
      model: ../../models/tiny_yolov8.onnx
      input_width: 64
      input_height: 64
