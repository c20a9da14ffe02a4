#include "stagvio/mask_refiner.hpp"

namespace stagvio {

// Out of line so the vtable and typeinfo live in the library.
IMaskRefiner::~IMaskRefiner() = default;

}  // namespace stagvio
