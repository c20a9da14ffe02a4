#include "stagvio/detector.hpp"

namespace stagvio {

// Out of line so the vtable and typeinfo live in the library.
IDetector::~IDetector() = default;

}  // namespace stagvio
