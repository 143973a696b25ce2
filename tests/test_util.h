// Helpers shared by the test programs.
#pragma once

#include <cstdlib>
#include <string>

namespace vopt::testing {

// A file of the repository's data/ (or of $VOPT_TEST_DATA when set).
inline std::string DataPath(const std::string& name) {
  const char* dir = std::getenv("VOPT_TEST_DATA");
  return std::string(dir != nullptr && *dir != '\0' ? dir : VOPT_DATA_DIR) + "/" + name;
}

}  // namespace vopt::testing
