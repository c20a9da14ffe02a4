#pragma once
// What a call throws, told apart by whether replay() skips past it.

#include <functional>
#include <string>

#include "stagvio/core/status.hpp"

namespace stagvio::test {

/// "IoError: <message>" for an IoError (replay() skips that frame and goes
/// on), "Error: <message>" for any other Error (it stops the run), "" when
/// `f` throws nothing.
inline std::string thrownBy(const std::function<void()>& f) {
  try {
    f();
  } catch (const IoError& e) {
    return std::string("IoError: ") + e.what();
  } catch (const Error& e) {
    return std::string("Error: ") + e.what();
  }
  return "";
}

}  // namespace stagvio::test
