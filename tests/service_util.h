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

// A push over `raw` that bypasses the client library: header h, then v's
// values in one chunk, then the end of the stream; the server's status.
// *written (when given): whether both messages were written (the server may
// end the call after the header).
inline grpc::Status RawPush(RawStub& raw, const pb::TimestepHeader& h, const vopt::engine::Volume& v,
                            bool* written = nullptr) {
  grpc::ClientContext ctx;
  pb::PushTimestepResponse resp;
  auto w = raw.stub->PushTimestep(&ctx, &resp);
  pb::PushTimestepRequest m;
  *m.mutable_header() = h;
  bool ok = w->Write(m);
  m.Clear();
  m.set_chunk(v.data.data(), v.data.size() * 4);
  ok = w->Write(m) && ok;
  if (written) *written = ok;
  w->WritesDone();
  return w->Finish();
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
