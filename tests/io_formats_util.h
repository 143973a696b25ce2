// Helpers for the volume-format tests (io_nrrd_test, io_vti_test,
// io_metaimage_test): the committed files under tests/data/formats, a fresh
// folder per test, and comparison against the reference NRRD.
#pragma once

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

#include "vopt/engine/io.h"

namespace vopt::testing {

namespace fs = std::filesystem;

// A file of tests/data/formats (see its README.md and make_files.py).
inline std::string FormatsFile(const std::string& name) {
  return std::string(VOPT_TEST_FILES_DIR) + "/formats/" + name;
}

inline std::string ReadFileBytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

inline void WriteFileBytes(const std::string& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

// A fresh directory per test, removed at the end.
class FormatsTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::temp_directory_path() / ("vopt_formats_" + std::to_string(::getpid()) + "_" +
                                        info->test_suite_name() + "_" + info->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  std::string Path(const std::string& name) const { return (dir_ / name).string(); }
  std::string Write(const std::string& name, const std::string& bytes) const {
    WriteFileBytes(Path(name), bytes);
    return Path(name);
  }
  // A committed file with one substring replaced (which must be there).
  std::string Edited(const std::string& name, const std::string& from, const std::string& to) {
    std::string bytes = ReadFileBytes(FormatsFile(name));
    const size_t at = bytes.find(from);
    EXPECT_NE(at, std::string::npos) << from << " not in " << name;
    if (at != std::string::npos) bytes.replace(at, from.size(), to);
    return Write("edited" + std::to_string(++edits_) + "_" + name, bytes);
  }

  fs::path dir_;
  int edits_ = 0;
};

// Same shape, spacing, origin and bit-identical voxels.
inline void ExpectSameVolume(const engine::Volume& want, const engine::Volume& got) {
  EXPECT_EQ(got.nx, want.nx);
  EXPECT_EQ(got.ny, want.ny);
  EXPECT_EQ(got.nz, want.nz);
  EXPECT_EQ(got.sx, want.sx);
  EXPECT_EQ(got.sy, want.sy);
  EXPECT_EQ(got.sz, want.sz);
  EXPECT_EQ(got.ox, want.ox);
  EXPECT_EQ(got.oy, want.oy);
  EXPECT_EQ(got.oz, want.oz);
  ASSERT_EQ(got.data.size(), want.data.size());
  size_t mismatches = 0;
  for (size_t i = 0; i < want.data.size(); ++i) {
    if (std::memcmp(&got.data[i], &want.data[i], sizeof(float)) != 0 && ++mismatches <= 5) {
      ADD_FAILURE() << "voxel " << i << ": " << got.data[i] << " != " << want.data[i];
    }
  }
  EXPECT_EQ(mismatches, 0u);
}

// Reads path (with options) and compares it with the reference file.
inline void ExpectMatchesReference(const std::string& path, const std::string& reference,
                                   const engine::VolumeReadOptions& options = {}) {
  SCOPED_TRACE(path);
  engine::StatusOr<engine::Volume> ref = engine::ReadVolume(reference);
  ASSERT_TRUE(ref.ok()) << ref.status().ToString();
  engine::StatusOr<engine::Volume> v = engine::ReadVolume(path, options);
  ASSERT_TRUE(v.ok()) << v.status().ToString();
  ExpectSameVolume(*ref, *v);
}

// The Python that has Debian's vtk module, or "" (with why) when none.
inline bool VtkPythonWorks(std::string* why) {
  const std::string cmd = std::string(VOPT_TEST_PYTHON) + " -c 'import vtk' >/dev/null 2>&1";
  if (std::system(cmd.c_str()) != 0) {
    *why = std::string(VOPT_TEST_PYTHON) +
           " -c 'import vtk' failed: install python3-paraview (or python3-vtk9) to generate files with VTK";
    return false;
  }
  return true;
}

}  // namespace vopt::testing

// gmock's HasSubstr without gmock.
#define EXPECT_CONTAINS(text, part)                                        \
  EXPECT_NE(std::string(text).find(part), std::string::npos)              \
      << "\"" << (text) << "\" does not contain \"" << (part) << "\""

// A failed status with the code, one line, naming the file and the keyword.
#define EXPECT_REFUSED(status_expr, want_code, file_path, keyword)                        \
  do {                                                                                   \
    const ::vopt::engine::Status s_ = (status_expr);                                     \
    EXPECT_FALSE(s_.ok());                                                               \
    EXPECT_EQ(s_.code(), (want_code)) << s_.ToString();                                  \
    EXPECT_CONTAINS(s_.message(), ::vopt::testing::fs::path(file_path).filename().string()); \
    EXPECT_CONTAINS(s_.message(), keyword);                                              \
    EXPECT_EQ(s_.message().find('\n'), std::string::npos) << s_.message();               \
  } while (0)
