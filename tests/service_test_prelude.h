// The service tests' common includes and names (one service_test binary
// from service_test.cc, service_options_test.cc, service_security_test.cc
// and service_faults_test.cc). Test-only: the names are TU-local.
#pragma once

#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <condition_variable>
#include <map>
#include <mutex>
#include <optional>
#include <cstdio>
#include <filesystem>
#include <future>
#include <fstream>
#include <sstream>
#include <thread>

#include "grpc/health/v1/health.grpc.pb.h"
#include "vopt/client/client.h"
#include "vopt/engine/camera_terms.h"
#include "vopt/engine/engine.h"
#include "vopt/engine/io.h"
#include "vopt/engine/metric.h"
#include "vopt/server/server.h"
#include "../server/src/auth.h"
#include "vopt/v1/view_optimiser.grpc.pb.h"
#include "vopt/wire/convert.h"
#include "vopt/engine/crc32c.h"
#include "service_fixtures.h"
#include "tls_certs.h"
#include "service_util.h"

namespace {

using namespace std::chrono_literals;
using vopt::testing::HeaderFor;
using vopt::testing::RawStub;
using vopt::testing::WaitForNoStaging;
using vopt::client::Client;
using vopt::client::ClientOptions;
using vopt::client::SceneSettings;
using vopt::engine::DataType;
using vopt::engine::Pose;
using vopt::engine::StatusCode;
using vopt::engine::Volume;
using vopt::server::Server;
using vopt::server::ServerOptions;
namespace pb = vopt::v1;

using vopt::testing::Connect;
using vopt::testing::DimsOf;
using vopt::testing::LoopbackOptions;
using vopt::testing::Push;
using vopt::testing::SmallScene;
using vopt::testing::StartServer;
using vopt::testing::TestVolume;
using vopt::testing::MakeTestCerts;
using vopt::testing::Slurp;
using vopt::testing::TestCerts;
using vopt::testing::TlsOptions;

}  // namespace
