#include "stagvio/backend/factor.hpp"

namespace stagvio::backend {

Factor::~Factor() = default;

}  // namespace stagvio::backend
