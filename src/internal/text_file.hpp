#pragma once
// Reading text inputs safely: a device or pipe given as a file
// (/dev/urandom, /dev/zero) would be read until memory runs out.

#include <filesystem>
#include <string>

#include "stagvio/core/status.hpp"

namespace stagvio::detail {

/// Throws IoError "PATH: not a regular file; WHAT" for an existing path that
/// is not a regular file (a missing one is left to the open's own error).
inline void requireRegularFile(const std::string& path, const char* what) {
  std::error_code ec;
  if (std::filesystem::exists(path, ec) && !std::filesystem::is_regular_file(path, ec)) {
    throw IoError(path + ": not a regular file; " + what);
  }
}

/// Removes a UTF-8 byte-order mark from the start of a file's first line
/// (spreadsheet tools write one; the header would otherwise not read as a
/// '#' comment).
inline void stripUtf8Bom(std::size_t line_no, std::string* line) {
  if (line_no == 1 && line->compare(0, 3, "\xEF\xBB\xBF") == 0) line->erase(0, 3);
}

}  // namespace stagvio::detail
