// The CLI's local mode: a volume file, the engine in-process.
#pragma once

#include <string>
#include <vector>

namespace vopt::cli {

// eval | best | map | render; argv after the subcommand. Returns the exit code.
int RunLocal(const std::string& command, const std::vector<std::string>& argv);

// One line on stderr ("vopt: <message>"), exit code 1.
int Fail(const std::string& message);

// A progress bar on stderr for work that takes more than a second; silent
// when stderr is not a terminal or when quiet.
class ProgressBar {
 public:
  ProgressBar(std::string label, bool quiet);
  ~ProgressBar();
  void Update(size_t done, size_t total);

 private:
  std::string label_;
  bool enabled_;
  bool drawn_ = false;
  double start_;
};

}  // namespace vopt::cli
