#pragma once
/// \file mask_refiner.hpp
/// Stage 2b: geometry-oriented refinement of the union mask M_t into
/// M_t^ref (paper Eq. 5-6).

#include <opencv2/core.hpp>
#include <string>

#include "stagvio/export.hpp"

namespace stagvio {

/// Contract: `refine` takes a CV_8UC1 0/255 mask and returns one of the same
/// size and type; it must not modify its input. Throws InvalidArgumentError
/// for another type.
class STAGVIO_EXPORT IMaskRefiner {
 public:
  virtual ~IMaskRefiner();
  virtual cv::Mat refine(const cv::Mat& mask) = 0;
  virtual std::string name() const = 0;
};

}  // namespace stagvio
