%YAML:1.0
# `stagvio detect` with YOLOX-nano (ONNX, raw grid output) from the shared
# material (paths relative to this file). See docs/models.md.
image_width: 768
image_height: 576
stagvio:
  detector:
    type: onnx_yolo
    onnx_yolo:
      model: ../../shared/models/yolox-nano/yolox_nano.onnx
      input_width: 416
      input_height: 416
      layout: yolox
      resize: letterbox_top_left
      rgb: false
      input_scale: 1.0
      confidence_threshold: 0.3
