#pragma once
// The message a config's YAML text is rejected with, for the config tests.

#include <string>

#include "stagvio/pipeline/config.hpp"

namespace stagvio::test {

/// The ConfigError's message parseConfig(yaml, source) throws, or "" when it loads.
inline std::string configErrorOf(const std::string& yaml, const std::string& source) {
  try {
    (void)parseConfig(yaml, source);
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

/// The ConfigError's message loadConfig(path) throws, or "" when it loads.
inline std::string configFileErrorOf(const std::string& path) {
  try {
    (void)loadConfig(path);
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

}  // namespace stagvio::test
