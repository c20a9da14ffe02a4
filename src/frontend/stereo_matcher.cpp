#include "stagvio/frontend/stereo_matcher.hpp"

#include "stagvio/pipeline/options_description.hpp"

namespace stagvio::frontend {

Status StereoMatcherOptions::validate() const { return validateOptions(*this, "stagvio.stereo"); }

}  // namespace stagvio::frontend
