// PushTimestep's reactor and what it is handed: the staging limits and
// account, the held (resumable) uploads, the idle watch, the counters, the
// metrics, the scene core and the MPI role. The service owns one PushPath
// and hands it to every push; a reactor sees nothing else of the service.
#pragma once

#include <grpcpp/grpcpp.h>

#include <atomic>
#include <cstdint>

#include "auth.h"
#include "held_uploads.h"
#include "idle_watch.h"
#include "latency_recorder.h"
#include "metrics.h"
#include "mpi_role.h"
#include "push_staging.h"
#include "vopt/core/scene_core.h"
#include "vopt/server/server.h"
#include "vopt/v1/view_optimiser.grpc.pb.h"

namespace vopt::server {

struct PushCounters {
  std::atomic<uint64_t> pushes{0}, failed{0}, bytes{0};
  LatencyRecorder latency;
};

// ServerOptions' staging limits with their defaults applied (the rule is
// ServerOptions', stated once there).
StagingLimits StagingLimitsFor(const ServerOptions& options);

struct PushPath {
  PushPath(const ServerOptions& options, MpiRole* role, std::atomic<int>* in_flight, Metrics* metrics);

  core::SceneCore* core = nullptr;  // set once the service's core exists (null on MPI ranks > 0)
  MpiRole* const role;              // null: not an MPI service
  std::atomic<int>* const in_flight;  // the service's calls in flight (drain waits for 0)
  Metrics* const metrics;
  StagingLimits limits;
  StagingAccount staging;
  HeldUploads held;  // after staging: a held push gives its share back as it goes
  IdleWatch idle;
  PushCounters counters;
};

// A reactor for one PushTimestep stream of an admitted caller (caller: its
// ACL entry, null without an ACL).
grpc::ServerReadReactor<pb::PushTimestepRequest>* StartPush(PushPath& path, grpc::CallbackServerContext* ctx,
                                                           pb::PushTimestepResponse* resp,
                                                           const Acl::Caller* caller);

}  // namespace vopt::server
