// Runs the vopt CLI (VOPT_CLI_PATH) as a user does: its exit code, stdout
// and stderr.
#pragma once

#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <string>

namespace vopt {

struct Run {
  int code;
  std::string out, err;
};

inline Run Vopt(const std::string& args) {
  const auto dir = std::filesystem::temp_directory_path();
  const std::string err_path = (dir / ("vopt_cli_err_" + std::to_string(::getpid()))).string();
  const std::string cmd = std::string(VOPT_CLI_PATH) + " " + args + " 2>" + err_path;
  Run r;
  FILE* p = popen(cmd.c_str(), "r");
  std::array<char, 4096> buf;
  size_t n;
  while ((n = fread(buf.data(), 1, buf.size(), p)) > 0) r.out.append(buf.data(), n);
  r.code = WEXITSTATUS(pclose(p));
  FILE* e = fopen(err_path.c_str(), "r");
  while (e && (n = fread(buf.data(), 1, buf.size(), e)) > 0) r.err.append(buf.data(), n);
  if (e) fclose(e);
  std::filesystem::remove(err_path);
  return r;
}

}  // namespace vopt
