#include "stagvio/prompt_tracker.hpp"

namespace stagvio {

// Out of line so the vtable and typeinfo live in the library.
IPromptTracker::~IPromptTracker() = default;

}  // namespace stagvio
