// Helpers the service tests share: a raw stub (for what the client library
// never sends), the header of an f32 push, and a wait for staging to drain.
#pragma once

#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include <chrono>
#include <memory>
#include <string>
#include <thread>

#include "vopt/client/client.h"
#include "vopt/engine/crc32c.h"
#include "vopt/engine/types.h"
#include "vopt/v1/view_optimiser.grpc.pb.h"

namespace vopt::testing {

namespace pb = ::vopt::v1;

struct RawStub {
  std::shared_ptr<grpc::Channel> channel;
  std::unique_ptr<pb::ViewOptimiser::Stub> stub;
  explicit RawStub(const std::string& address)
      : channel(grpc::CreateChannel(address, grpc::InsecureChannelCredentials())),
        stub(pb::ViewOptimiser::NewStub(channel)) {}
};

inline pb::TimestepHeader HeaderFor(const std::string& scene, int64_t step, const vopt::engine::Volume& v) {
  pb::TimestepHeader h;
  h.set_scene(scene);
  h.set_step(step);
  h.set_nx(v.nx);
  h.set_ny(v.ny);
  h.set_nz(v.nz);
  h.set_dtype(pb::DATA_TYPE_F32);
  h.set_total_bytes(v.data.size() * 4);
  h.set_crc32c(vopt::Crc32c(v.data.data(), v.data.size() * 4));
  return h;
}

inline vopt::client::ServerStats WaitForNoStaging(vopt::client::Client& c) {
  vopt::client::ServerStats st;
  for (int i = 0; i < 200; ++i) {
    auto s = c.GetStats();
    EXPECT_TRUE(s.ok());
    st = *s;
    if (st.staging_bytes == 0 && st.pushes_in_progress == 0) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return st;
}

}  // namespace vopt::testing
