%YAML:1.0
image_width: 64
image_height: 64
stagvio:
  detector:
    type: onnx_yolo
    onnx_yolo:
      model: no_such_model.onnx
