#include "stagvio/feature_redistributor.hpp"

namespace stagvio {

// Out of line so the vtable and typeinfo live in the library.
IFeatureRedistributor::~IFeatureRedistributor() = default;

}  // namespace stagvio
