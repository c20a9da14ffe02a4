#include "stagvio/feature_tracker.hpp"

namespace stagvio {

// Out of line so the vtable and typeinfo live in the library.
IFeatureTracker::~IFeatureTracker() = default;

}  // namespace stagvio
