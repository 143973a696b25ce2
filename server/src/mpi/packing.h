// Byte packing for the MPI service's commands (same build on every rank:
// plain structs go as their bytes).
#pragma once

#include <cstdint>
#include <cstring>
#include <string>
#include <type_traits>
#include <vector>

#include "vopt/engine/types.h"

namespace vopt::server::mpi {

class Packer {
 public:
  template <class T>
  void Put(const T& x) {
    static_assert(std::is_trivially_copyable_v<T>);
    const auto* b = reinterpret_cast<const char*>(&x);
    bytes_.append(b, sizeof x);
  }
  void PutString(const std::string& s) {
    Put<uint64_t>(s.size());
    bytes_.append(s);
  }
  template <class T>
  void PutVector(const std::vector<T>& v) {
    static_assert(std::is_trivially_copyable_v<T>);
    Put<uint64_t>(v.size());
    bytes_.append(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(T));
  }
  void PutConfig(const engine::ViewConfig& c) {
    Put(c.camera);
    Put(c.metric);
    Put(c.tf.density);
    PutVector(c.tf.table);
  }
  std::string& bytes() { return bytes_; }

 private:
  std::string bytes_;
};

// Reads what a Packer wrote; a short buffer reads zeros (never past the end).
class Unpacker {
 public:
  explicit Unpacker(const std::string& b) : b_(b) {}
  template <class T>
  T Get() {
    static_assert(std::is_trivially_copyable_v<T>);
    T x{};
    if (at_ + sizeof x <= b_.size()) memcpy(&x, b_.data() + at_, sizeof x);
    at_ += sizeof x;
    return x;
  }
  std::string GetString() {
    const uint64_t n = std::min<uint64_t>(Get<uint64_t>(), at_ <= b_.size() ? b_.size() - at_ : 0);
    std::string s = b_.substr(std::min(at_, b_.size()), n);
    at_ += n;
    return s;
  }
  template <class T>
  std::vector<T> GetVector() {
    const uint64_t left = at_ <= b_.size() ? b_.size() - at_ : 0;
    const uint64_t n = std::min<uint64_t>(Get<uint64_t>(), left / sizeof(T));
    std::vector<T> v(n);
    if (n > 0) memcpy(v.data(), b_.data() + at_, n * sizeof(T));
    at_ += n * sizeof(T);
    return v;
  }
  engine::ViewConfig GetConfig() {
    engine::ViewConfig c;
    c.camera = Get<engine::CameraOptions>();
    c.metric = Get<engine::MetricOptions>();
    c.tf.density = Get<float>();
    c.tf.table = GetVector<std::array<float, 4>>();
    return c;
  }

 private:
  const std::string& b_;
  size_t at_ = 0;
};

}  // namespace vopt::server::mpi
