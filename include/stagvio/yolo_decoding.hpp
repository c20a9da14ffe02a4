#pragma once
/// \file yolo_decoding.hpp
/// The model-independent parts of the YOLO-family detectors
/// (`OnnxYoloDetector`, `DarknetYoloDetector`): letterbox preprocessing and
/// its inverse, decoding of the common output layouts, confidence and class
/// filtering, and class-wise non-maximum suppression. See docs/models.md.

#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "stagvio/detection.hpp"
#include "stagvio/export.hpp"
#include "stagvio/status.hpp"

namespace stagvio {

/// How an image is fitted into the network's fixed input.
enum class ResizeMode {
  kLetterbox,         ///< keep aspect, centre, pad the borders (Ultralytics YOLOv5/v8/v11)
  kLetterboxTopLeft,  ///< keep aspect, image at the top-left, pad right/bottom (YOLOX)
  kStretch,           ///< resize to the input size ignoring aspect (Darknet)
};
STAGVIO_EXPORT const char* toString(ResizeMode mode);
/// "letterbox", "letterbox_top_left", "stretch"; false for anything else.
STAGVIO_EXPORT bool parseResizeMode(const std::string& text, ResizeMode* out);

/// The mapping between image and network-input pixel coordinates (box.hpp
/// convention in both): input = image * scale + pad.
struct STAGVIO_EXPORT Letterbox {
  cv::Size image_size;    ///< original image, px
  cv::Size input_size;    ///< network input, px
  cv::Size resized_size;  ///< the image's size inside the input, px
  double scale_x = 1.0, scale_y = 1.0;  ///< resized / original (equal up to rounding unless stretched)
  double pad_x = 0.0, pad_y = 0.0;      ///< offset of the resized image in the input, px

  Box toImage(const Box& input_box) const;
  Box toInput(const Box& image_box) const;
};

/// The letterbox for fitting `image` into `input`. Throws InvalidArgumentError on empty sizes.
STAGVIO_EXPORT Letterbox computeLetterbox(const cv::Size& image, const cv::Size& input, ResizeMode mode);

/// `image` (CV_8UC1 replicated to 3 channels, or CV_8UC3) resized and padded with `pad_value`
/// into a CV_8UC3 of `lb.input_size`.
STAGVIO_EXPORT cv::Mat applyLetterbox(const cv::Mat& image, const Letterbox& lb, double pad_value);

/// Output tensor layouts (N candidates, C classes). Coordinates are in
/// network-input pixels unless noted.
enum class YoloLayout {
  kAuto,      ///< chosen from the output shape by `detectYoloLayout`
  kYoloV8,    ///< [1, 4+C, N]: cx, cy, w, h, C class scores (YOLOv8, YOLO11 "output0")
  kYoloV5,    ///< [1, N, 5+C]: cx, cy, w, h, objectness, C class scores; score = obj * cls
  kEndToEnd,  ///< [1, N, 6]: x0, y0, x1, y1, score, class_id (NMS-free / end-to-end exports: YOLOv10, YOLO26)
  kYolox,     ///< [1, G, 5+C] raw grid, G = sum over strides 8/16/32 of (W/s)(H/s):
              ///< cx = (p0+gx)s, cy = (p1+gy)s, w = exp(p2)s, h = exp(p3)s, score = obj * cls
  kRtDetr,    ///< [1, N, 4+C]: cx, cy, w, h normalised to [0, 1] of the input, C class scores (RT-DETR)
  kDarknet,   ///< [N, 5+C] per YOLO layer (OpenCV's Darknet region output): cx, cy, w, h in [0, 1]
              ///< of the input, objectness, C class scores already multiplied by objectness
};
STAGVIO_EXPORT const char* toString(YoloLayout layout);
/// "auto", "yolov8", "yolov5", "end2end", "yolox", "rtdetr", "darknet"; false otherwise.
STAGVIO_EXPORT bool parseYoloLayout(const std::string& text, YoloLayout* out);

/// The layout of an output of `shape` ([1, A, B] or [A, B]) for a network of
/// `input_size`. The documented rule, in order:
///   1. A < B                                  -> kYoloV8 (channels first: N anchors > 4 + C)
///   2. B == 6                                 -> kEndToEnd
///   3. A == (W/8)(H/8) + (W/16)(H/16) + (W/32)(H/32) -> kYolox
///   4. otherwise                              -> kYoloV5
/// RT-DETR, single-class YOLOv5 ([1, N, 6]) and decoded YOLOX exports must be
/// configured explicitly (the latter decode as kYoloV5). Throws
/// InvalidArgumentError for shapes that fit no layout.
STAGVIO_EXPORT YoloLayout detectYoloLayout(const std::vector<int>& shape, const cv::Size& input_size);

/// The COCO-80 indices of the potentially dynamic classes: person (0),
/// vehicles (1 bicycle ... 8 boat) and animals (14 bird ... 23 giraffe).
STAGVIO_EXPORT std::vector<int> cocoDynamicClasses();

/// Filtering after decoding, shared by the YOLO-family detectors.
struct STAGVIO_EXPORT YoloPostprocessOptions {
  float confidence_threshold = 0.25f;  ///< minimum score (obj * cls where the layout has obj), in [0, 1]
  float nms_iou_threshold = 0.45f;     ///< class-wise NMS: suppress boxes with IoU above this, in [0, 1]
  int max_detections = 100;            ///< kept after NMS (highest scores first), >= 1
  /// Class indices that become detections; empty = every class. Default: `cocoDynamicClasses()`.
  std::vector<int> dynamic_classes = cocoDynamicClasses();

  Status validate() const;
};

/// Decodes one output tensor into candidates in network-input pixels with
/// score >= threshold and a dynamic class (one per candidate: its best
/// class), before NMS. `layout` must not be kAuto. Throws
/// InvalidArgumentError naming the expected shape when `output` does not fit
/// the layout.
STAGVIO_EXPORT Detections decodeYoloOutput(const cv::Mat& output, YoloLayout layout, const cv::Size& input_size,
                                           const YoloPostprocessOptions& options);

/// Greedy non-maximum suppression within each class: highest score first,
/// a box is dropped when its IoU with a kept box of the same class exceeds
/// `iou_threshold`. Returns at most `max_detections`, by decreasing score.
STAGVIO_EXPORT Detections nmsClassWise(Detections detections, double iou_threshold, int max_detections);

}  // namespace stagvio
