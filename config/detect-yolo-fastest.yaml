%YAML:1.0
# `stagvio detect` with Yolo-Fastest 1.1 (Darknet) from the shared material
# (paths relative to this file). See docs/models.md.
image_width: 768
image_height: 576
stagvio:
  detector:
    type: darknet_yolo
    darknet_yolo:
      cfg: ../../shared/models/yolo-fastest-1.1/yolo-fastest-1.1.cfg
      weights: ../../shared/models/yolo-fastest-1.1/yolo-fastest-1.1.weights
      input_width: 320
      input_height: 320
      confidence_threshold: 0.3
      nms_iou_threshold: 0.45
