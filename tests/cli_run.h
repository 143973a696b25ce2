// Runs the vopt CLI (VOPT_CLI_PATH) as a user does: its exit code, stdout
// and stderr.
#pragma once

#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <string>

#include "vopt/engine/io.h"
#include "vopt/engine/types.h"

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

// A file name in the temporary folder, unique to this process.
inline std::string TempPath(const std::string& name) {
  return (std::filesystem::temp_directory_path() / (std::to_string(::getpid()) + "_" + name)).string();
}

// An n^3 volume of f(i, j, k), written as NRRD to TempPath(name).
template <class F>
std::string WriteVolume(const std::string& name, int n, F f) {
  engine::Volume v;
  v.nx = v.ny = v.nz = n;
  v.data.resize(v.voxel_count());
  for (int k = 0; k < v.nz; ++k)
    for (int j = 0; j < v.ny; ++j)
      for (int i = 0; i < v.nx; ++i) v.data[i + v.nx * (j + v.ny * static_cast<size_t>(k))] = f(i, j, k);
  const std::string path = TempPath(name);
  if (!engine::WriteNrrd(path, v, false).ok()) return "";
  return path;
}

}  // namespace vopt
