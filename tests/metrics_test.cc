// Prometheus /metrics (--metrics-listen) and grpc.reflection.v1, against an
// in-process server on loopback (CPU engine, small volumes). /metrics is
// fetched with a plain HTTP/1.0 GET over a socket and its text format parsed.
#include <arpa/inet.h>
#include <google/protobuf/descriptor.pb.h>
#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <mutex>
#include <optional>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <tuple>
#include <utility>
#include <vector>

#include "service_fixtures.h"
#include "grpc/reflection/v1/reflection.grpc.pb.h"
#include "vopt/core/scene_settings.h"
#include "vopt/client/client.h"
#include "vopt/server/server.h"
#include "vopt/v1/view_optimiser.grpc.pb.h"

namespace {

using namespace std::chrono_literals;
using vopt::client::Client;
using vopt::client::ClientOptions;
using vopt::client::SceneSettings;
using vopt::engine::DataType;
using vopt::engine::Pose;
using vopt::server::Server;
using vopt::server::ServerOptions;
namespace pb = vopt::v1;
namespace rpb = grpc::reflection::v1;

#ifdef VOPT_SERVER_PATH
// Runs a shell command; its wait status and its stdout (with stderr when the
// command redirects it).
std::pair<int, std::string> RunCommand(const std::string& cmd) {
  std::string out;
  FILE* p = popen(cmd.c_str(), "r");
  if (p == nullptr) return {-1, "popen failed: " + cmd};
  char buf[4096];
  size_t n;
  while ((n = fread(buf, 1, sizeof buf, p)) > 0) out.append(buf, n);
  return {pclose(p), out};
}
#endif

// ------------------------------------------------------------ /metrics

std::string HttpGet(int port, const std::string& path) {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  if (fd < 0) return "";
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(static_cast<uint16_t>(port));
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  std::string out;
  if (connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0) {
    const std::string req = "GET " + path + " HTTP/1.0\r\nHost: 127.0.0.1\r\n\r\n";
    if (write(fd, req.data(), req.size()) == static_cast<ssize_t>(req.size())) {
      char buf[65536];
      ssize_t n;
      while ((n = read(fd, buf, sizeof buf)) > 0) out.append(buf, static_cast<size_t>(n));
    }
  }
  close(fd);
  return out;
}

struct Sample {
  std::string name;
  std::map<std::string, std::string> labels;
  double value = 0;
};

// The Prometheus text format (0.0.4): `name{k="v",...} value` lines.
std::vector<Sample> Parse(const std::string& body) {
  std::vector<Sample> out;
  std::istringstream in(body);
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    Sample s;
    size_t i = line.find_first_of("{ ");
    if (i == std::string::npos) continue;
    s.name = line.substr(0, i);
    if (line[i] == '{') {
      ++i;
      while (i < line.size() && line[i] != '}') {
        const size_t eq = line.find('=', i);
        const std::string key = line.substr(i, eq - i);
        std::string value;
        size_t j = eq + 2;  // past ="
        for (; j < line.size() && line[j] != '"'; ++j) {
          if (line[j] == '\\' && j + 1 < line.size()) ++j;
          value += line[j];
        }
        s.labels[key] = value;
        i = j + 1;
        if (i < line.size() && line[i] == ',') ++i;
      }
      ++i;  // past }
    }
    s.value = std::strtod(line.c_str() + i, nullptr);
    out.push_back(std::move(s));
  }
  return out;
}

class Scrape {
 public:
  explicit Scrape(int port) {
    raw_ = HttpGet(port, "/metrics");
    const size_t body = raw_.find("\r\n\r\n");
    ok_ = raw_.rfind("HTTP/1.", 0) == 0 && raw_.find(" 200 ") != std::string::npos && body != std::string::npos;
    if (ok_) samples_ = Parse(raw_.substr(body + 4));
  }
  bool ok() const { return ok_; }
  const std::string& raw() const { return raw_; }
  // The sample with exactly these labels.
  std::optional<double> Get(const std::string& name, const std::map<std::string, std::string>& labels = {}) const {
    for (const auto& s : samples_) {
      if (s.name == name && s.labels == labels) return s.value;
    }
    return std::nullopt;
  }
  double Value(const std::string& name, const std::map<std::string, std::string>& labels = {}) const {
    return Get(name, labels).value_or(-1);
  }
  // Any series (of any name) carrying label=value.
  bool AnyWithLabel(const std::string& label, const std::string& value) const {
    for (const auto& s : samples_) {
      auto it = s.labels.find(label);
      if (it != s.labels.end() && it->second == value) return true;
    }
    return false;
  }

 private:
  std::string raw_;
  bool ok_ = false;
  std::vector<Sample> samples_;
};

// ------------------------------------------------------------ fixtures

vopt::engine::Volume TestVolume(int n) {
  vopt::engine::Volume v;
  v.nx = n;
  v.ny = n - 2;
  v.nz = n + 2;
  v.data.resize(v.voxel_count());
  for (int k = 0; k < v.nz; ++k)
    for (int j = 0; j < v.ny; ++j)
      for (int i = 0; i < v.nx; ++i) {
        const float x = (i - 0.5f * v.nx) / v.nx, y = (j - 0.5f * v.ny) / v.ny, z = (k - 0.5f * v.nz) / v.nz;
        v.data[i + v.nx * (j + v.ny * static_cast<size_t>(k))] = std::exp(-20.0f * (x * x + 2 * y * y + 0.5f * z * z)) + 0.1f * x;
      }
  return v;
}

// The shared small scene, with no automatic search: the counts below are
// the calls made, nothing more.
SceneSettings SmallScene() {
  SceneSettings s = vopt::testing::SmallScene();
  s.auto_search = vopt::core::AutoSearch::kNever;
  return s;
}

ServerOptions MetricsOptions() {
  ServerOptions o = vopt::testing::LoopbackOptions();
  o.metrics_listen = "127.0.0.1:0";
  return o;
}

using vopt::testing::Connect;

using L = std::map<std::string, std::string>;

TEST(MetricsTest, CountersMoveAndDeletedScenesGo) {
  auto started = Server::Start(MetricsOptions());
  ASSERT_TRUE(started.ok()) << started.status().ToString();
  auto& server = *started;
  ASSERT_GT(server->metrics_port(), 0);
  const int port = server->metrics_port();

  Scrape before(port);
  ASSERT_TRUE(before.ok()) << before.raw().substr(0, 300);
  // Every vopt RPC's OK series exists (at 0) before any call.
  EXPECT_EQ(before.Value("vopt_rpc_requests_total", {{"rpc", "BestView"}, {"code", "OK"}}), 0);
  EXPECT_EQ(before.Value("vopt_rpc_duration_seconds_count", {{"rpc", "PushTimestep"}}), 0);
  EXPECT_EQ(before.Value("vopt_push_bytes_total"), 0);
  EXPECT_EQ(before.Value("vopt_scenes"), 0);
  for (const char* kind : {"evaluate", "best_view", "map", "render", "upload"}) {
    EXPECT_EQ(before.Value("vopt_engine_seconds_total", {{"kind", kind}}), 0) << kind;
  }

  auto c = Connect(*server);
  ASSERT_TRUE(c->CheckHealth().ok());
  ASSERT_TRUE(c->CreateScene("m1", SmallScene()).ok());
  const auto v = TestVolume(20);
  const double bytes = static_cast<double>(v.data.size() * 4);
  ASSERT_TRUE(c->PushTimestep("m1", 0, v.data.data(), DataType::kF32, {v.nx, v.ny, v.nz}).ok());
  ASSERT_TRUE(c->EvaluateView("m1", Pose{0.3, 0.2}).ok());
  ASSERT_TRUE(c->EvaluateView("m1", Pose{0.5, 0.1}).ok());
  ASSERT_TRUE(c->BestView("m1").ok());
  ASSERT_TRUE(c->RenderView("m1", Pose{0.3, 0.2}).ok());
  {
    // No poses: INVALID_ARGUMENT before any engine work.
    auto ch = grpc::CreateChannel(server->address(), grpc::InsecureChannelCredentials());
    auto stub = pb::ViewOptimiser::NewStub(ch);
    grpc::ClientContext ctx;
    pb::EvaluateViewRequest req;
    req.set_scene("m1");
    pb::EvaluateViewResponse resp;
    ASSERT_EQ(stub->EvaluateView(&ctx, req, &resp).error_code(), grpc::StatusCode::INVALID_ARGUMENT);
    // A scene that does not exist: NOT_FOUND, and no series for that name.
    grpc::ClientContext ctx2;
    req.set_scene("nosuch");
    req.add_poses()->set_theta(0.1);
    ASSERT_EQ(stub->EvaluateView(&ctx2, req, &resp).error_code(), grpc::StatusCode::NOT_FOUND);
  }

  Scrape after(port);
  ASSERT_TRUE(after.ok());
  EXPECT_EQ(after.Value("vopt_rpc_requests_total", {{"rpc", "CreateScene"}, {"code", "OK"}}), 1);
  EXPECT_EQ(after.Value("vopt_rpc_requests_total", {{"rpc", "PushTimestep"}, {"code", "OK"}}), 1);
  EXPECT_EQ(after.Value("vopt_rpc_requests_total", {{"rpc", "EvaluateView"}, {"code", "OK"}}), 2);
  EXPECT_EQ(after.Value("vopt_rpc_requests_total", {{"rpc", "EvaluateView"}, {"code", "INVALID_ARGUMENT"}}), 1);
  EXPECT_EQ(after.Value("vopt_rpc_requests_total", {{"rpc", "EvaluateView"}, {"code", "NOT_FOUND"}}), 1);
  EXPECT_EQ(after.Value("vopt_rpc_requests_total", {{"rpc", "BestView"}, {"code", "OK"}}), 1);
  EXPECT_EQ(after.Value("vopt_rpc_requests_total", {{"rpc", "RenderView"}, {"code", "OK"}}), 1);
  EXPECT_EQ(after.Value("vopt_rpc_requests_total", {{"rpc", "grpc.health.v1.Health/Check"}, {"code", "OK"}}), 1);
  EXPECT_EQ(after.Value("vopt_rpc_duration_seconds_count", {{"rpc", "EvaluateView"}}), 4);
  EXPECT_GT(after.Value("vopt_rpc_duration_seconds_sum", {{"rpc", "BestView"}}), 0);
  EXPECT_EQ(after.Value("vopt_rpc_duration_seconds_bucket", {{"rpc", "EvaluateView"}, {"le", "+Inf"}}), 4);
  EXPECT_EQ(after.Value("vopt_rpc_duration_seconds_bucket", {{"rpc", "EvaluateView"}, {"le", "60"}}), 4)
      << "buckets up to 60 s";
  EXPECT_TRUE(after.Get("vopt_rpc_duration_seconds_bucket", {{"rpc", "EvaluateView"}, {"le", "0.0005"}}))
      << "buckets from 0.5 ms";
  EXPECT_EQ(after.Value("vopt_push_bytes_total"), bytes);
  EXPECT_EQ(after.Value("vopt_push_throughput_bytes_per_second_count"), 1);
  EXPECT_GT(after.Value("vopt_push_throughput_bytes_per_second_sum"), 0);
  EXPECT_EQ(after.Value("vopt_timesteps_landed_total", {{"scene", "m1"}}), 1);
  // A task's depth token goes just after its reply reached the client: the
  // depth gauges settle at 0 shortly after the last reply, not at once.
  auto settled = [&](const char* name, const std::map<std::string, std::string>& labels) {
    double v = -1;
    for (int i = 0; i < 500; ++i) {
      v = Scrape(port).Value(name, labels);
      if (v == 0) break;
      std::this_thread::sleep_for(10ms);
    }
    return v;
  };
  EXPECT_EQ(settled("vopt_queue_depth", {{"scene", "m1"}}), 0);
  EXPECT_FALSE(after.AnyWithLabel("scene", "nosuch"));
  for (const char* kind : {"evaluate", "best_view", "render", "upload"}) {
    EXPECT_GT(after.Value("vopt_engine_seconds_total", {{"kind", kind}}), 0) << kind;
  }
  EXPECT_EQ(after.Value("vopt_engine_seconds_total", {{"kind", "map"}}), 0);
  EXPECT_EQ(after.Value("vopt_scenes"), 1);
  EXPECT_GE(after.Value("vopt_resident_bytes"), bytes);
  EXPECT_EQ(after.Value("vopt_device_total_bytes"), 0);  // CPU engine
  EXPECT_EQ(after.Value("vopt_device_free_bytes"), 0);
  EXPECT_EQ(after.Value("vopt_staging_bytes"), 0);
  EXPECT_EQ(settled("vopt_executor_queue_depth", {}), 0);

  // Queue depth while a long map runs, then back to 0 once it is cancelled.
  {
    auto ch = grpc::CreateChannel(server->address(), grpc::InsecureChannelCredentials());
    auto stub = pb::ViewOptimiser::NewStub(ch);
    grpc::ClientContext ctx;
    pb::MapViewsRequest req;
    req.set_scene("m1");
    req.mutable_grid()->set_n_theta(1000);
    req.mutable_grid()->set_n_phi(1000);
    pb::MapViewsResponse resp;
    grpc::Status status;
    std::thread t([&] { status = stub->MapViews(&ctx, req, &resp); });
    // Until its first batches have run (engine time counts per batch).
    double depth = 0, exec = 0, map_s = 0;
    for (int i = 0; i < 1000 && !(depth >= 1 && map_s > 0); ++i) {
      Scrape s(port);
      depth = s.Value("vopt_queue_depth", {{"scene", "m1"}});
      exec = s.Value("vopt_executor_queue_depth");
      map_s = s.Value("vopt_engine_seconds_total", {{"kind", "map"}});
      std::this_thread::sleep_for(10ms);
    }
    ctx.TryCancel();
    t.join();
    EXPECT_EQ(depth, 1);
    EXPECT_EQ(exec, 1);
    EXPECT_GT(map_s, 0);
    EXPECT_EQ(status.error_code(), grpc::StatusCode::CANCELLED);
    double left = -1;
    for (int i = 0; i < 500; ++i) {  // the server side ends after the client's cancel
      left = Scrape(port).Value("vopt_queue_depth", {{"scene", "m1"}});
      if (left == 0) break;
      std::this_thread::sleep_for(10ms);
    }
    EXPECT_EQ(left, 0);
    EXPECT_EQ(Scrape(port).Value("vopt_rpc_requests_total", {{"rpc", "MapViews"}, {"code", "CANCELLED"}}), 1);
  }

  ASSERT_TRUE(c->DeleteScene("m1").ok());
  Scrape gone(port);
  ASSERT_TRUE(gone.ok());
  EXPECT_FALSE(gone.AnyWithLabel("scene", "m1")) << "a deleted scene's series are removed";
  EXPECT_EQ(gone.Value("vopt_scenes"), 0);
  EXPECT_EQ(gone.Value("vopt_resident_bytes"), 0);
  EXPECT_EQ(gone.Value("vopt_rpc_requests_total", {{"rpc", "DeleteScene"}, {"code", "OK"}}), 1);

  // A scene created again under the name starts from 0.
  ASSERT_TRUE(c->CreateScene("m1", SmallScene()).ok());
  Scrape again(port);
  EXPECT_EQ(again.Value("vopt_timesteps_landed_total", {{"scene", "m1"}}), 0);
  EXPECT_EQ(again.Value("vopt_queue_depth", {{"scene", "m1"}}), 0);
  server->Drain();
}

TEST(MetricsTest, AutoBestViewCountsAsSceneWork) {
  auto started = Server::Start(MetricsOptions());
  ASSERT_TRUE(started.ok()) << started.status().ToString();
  auto& server = *started;
  auto c = Connect(*server);
  SceneSettings s = SmallScene();
  s.auto_search = vopt::core::AutoSearch::kAlways;
  ASSERT_TRUE(c->CreateScene("auto", s).ok());
  const auto v = TestVolume(16);
  ASSERT_TRUE(c->PushTimestep("auto", 3, v.data.data(), DataType::kF32, {v.nx, v.ny, v.nz}).ok());
  double best = 0, depth = -1;
  for (int i = 0; i < 500; ++i) {  // the search after the push ends on its own
    Scrape sc(server->metrics_port());
    best = sc.Value("vopt_engine_seconds_total", {{"kind", "best_view"}});
    depth = sc.Value("vopt_queue_depth", {{"scene", "auto"}});
    if (best > 0 && depth == 0) break;
    std::this_thread::sleep_for(10ms);
  }
  EXPECT_GT(best, 0);
  EXPECT_EQ(depth, 0);
  server->Drain();
}

TEST(MetricsTest, NoMetricsWithoutTheFlag) {
  ServerOptions o = MetricsOptions();
  o.metrics_listen.clear();
  auto server = Server::Start(o);
  ASSERT_TRUE(server.ok());
  EXPECT_EQ((*server)->metrics_port(), 0);
}

// A socket listening on a loopback port; its port.
struct TakenPort {
  int fd = -1, port = 0;
  TakenPort() {
    fd = socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    socklen_t len = sizeof a;
    if (bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0 && listen(fd, 1) == 0 &&
        getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len) == 0) {
      port = ntohs(a.sin_port);
    }
  }
  ~TakenPort() { close(fd); }
};

TEST(MetricsTest, TakenPortFailsNamingIt) {
  TakenPort taken;
  ASSERT_GT(taken.port, 0);
  const std::string address = "127.0.0.1:" + std::to_string(taken.port);
  ServerOptions o = MetricsOptions();
  o.metrics_listen = address;
  auto server = Server::Start(o);
  ASSERT_FALSE(server.ok());
  EXPECT_NE(server.status().message().find("'" + address + "'"), std::string::npos) << server.status().ToString();
  EXPECT_NE(server.status().message().find("--metrics-listen"), std::string::npos);
#ifdef VOPT_SERVER_PATH
  // The executable: exits non-zero with the address on stderr.
  const std::string cmd = std::string(VOPT_SERVER_PATH) + " --engine cpu --listen 127.0.0.1:0 --metrics-listen " +
                          address + " 2>&1";
  const auto [rc, out] = RunCommand(cmd);
  ASSERT_TRUE(WIFEXITED(rc)) << out;
  EXPECT_NE(WEXITSTATUS(rc), 0) << out;
  EXPECT_NE(out.find("cannot serve metrics on '" + address + "'"), std::string::npos) << out;
#endif
}

#ifdef VOPT_SERVER_PATH
// Review finding 3, the executable: a second vopt-server on a port a server
// holds exits non-zero with one line naming the address (gRPC set
// SO_REUSEPORT, so it used to start and take half the connections).
TEST(MetricsTest, SecondServerOnTheSamePortExitsNamingIt) {
  ServerOptions o = MetricsOptions();
  o.metrics_listen.clear();
  auto first = Server::Start(o);
  ASSERT_TRUE(first.ok()) << first.status().ToString();
  const std::string address = (*first)->address();
  // timeout: before the fix the second server served on.
  const std::string cmd = "GRPC_VERBOSITY=NONE timeout 10 " + std::string(VOPT_SERVER_PATH) +
                          " --engine cpu --listen " + address + " 2>&1";
  const auto [rc, out] = RunCommand(cmd);
  ASSERT_TRUE(WIFEXITED(rc)) << out;
  EXPECT_NE(WEXITSTATUS(rc), 0) << out;
  EXPECT_NE(out.find("cannot listen on '" + address + "'"), std::string::npos) << out;
  EXPECT_EQ(std::count(out.begin(), out.end(), '\n'), 1) << out;
}

// --acl, the executable: a bad line stops it at start, exit 2, one line
// naming the file and the line; so does --acl with --auth-token-file.
TEST(MetricsTest, BadAclLineExitsNamingFileAndLine) {
  const std::string dir = ::testing::TempDir();
  const std::string acl = dir + "/bad-" + std::to_string(getpid()) + ".acl";
  {
    std::ofstream f(acl);
    f << "# comment\n" << std::string(64, 'a') << " run-* push,query\n" << std::string(64, 'b') << " * push,erase\n";
  }
  const std::string server = "GRPC_VERBOSITY=NONE timeout 10 " + std::string(VOPT_SERVER_PATH) +
                             " --engine cpu --listen 127.0.0.1:0 --acl " + acl;
  auto [rc, out] = RunCommand(server + " 2>&1");
  ASSERT_TRUE(WIFEXITED(rc)) << out;
  EXPECT_EQ(WEXITSTATUS(rc), 2) << out;
  EXPECT_NE(out.find(acl + ":3: action 'erase' unknown"), std::string::npos) << out;
  EXPECT_EQ(std::count(out.begin(), out.end(), '\n'), 1) << out;
  std::tie(rc, out) = RunCommand(server + " --auth-token-file " + acl + " 2>&1");
  ASSERT_TRUE(WIFEXITED(rc)) << out;
  EXPECT_EQ(WEXITSTATUS(rc), 2) << out;
  EXPECT_NE(out.find("--acl and --auth-token-file"), std::string::npos) << out;
  std::remove(acl.c_str());
}
#endif

// ------------------------------------------------------------ reflection v1

TEST(ReflectionV1Test, ListServicesAndFileContainingSymbol) {
  ServerOptions o = MetricsOptions();
  o.metrics_listen.clear();
  auto started = Server::Start(o);
  ASSERT_TRUE(started.ok());
  auto& server = *started;
  auto ch = grpc::CreateChannel(server->address(), grpc::InsecureChannelCredentials());
  auto stub = rpb::ServerReflection::NewStub(ch);
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + 10s);
  auto stream = stub->ServerReflectionInfo(&ctx);

  rpb::ServerReflectionRequest req;
  req.set_list_services("");
  ASSERT_TRUE(stream->Write(req));
  rpb::ServerReflectionResponse resp;
  ASSERT_TRUE(stream->Read(&resp));
  ASSERT_TRUE(resp.has_list_services_response()) << resp.DebugString();
  std::set<std::string> names;
  for (const auto& s : resp.list_services_response().service()) names.insert(s.name());
  for (const char* want : {"vopt.v1.ViewOptimiser", "grpc.health.v1.Health", "grpc.reflection.v1.ServerReflection",
                           "grpc.reflection.v1alpha.ServerReflection"}) {
    EXPECT_TRUE(names.count(want)) << want << " missing from " << resp.DebugString();
  }

  req.set_file_containing_symbol("vopt.v1.ViewOptimiser");
  ASSERT_TRUE(stream->Write(req));
  ASSERT_TRUE(stream->Read(&resp));
  ASSERT_TRUE(resp.has_file_descriptor_response()) << resp.DebugString();
  ASSERT_GE(resp.file_descriptor_response().file_descriptor_proto_size(), 1);
  google::protobuf::FileDescriptorProto file;
  ASSERT_TRUE(file.ParseFromString(resp.file_descriptor_response().file_descriptor_proto(0)));
  EXPECT_EQ(file.name(), "vopt/v1/view_optimiser.proto");
  EXPECT_EQ(file.package(), "vopt.v1");
  bool has_service = false;
  for (const auto& s : file.service()) has_service |= s.name() == "ViewOptimiser" && s.method_size() > 10;
  EXPECT_TRUE(has_service);
  std::set<std::string> files;  // the file and its imports (wrappers.proto)
  for (const auto& bytes : resp.file_descriptor_response().file_descriptor_proto()) {
    google::protobuf::FileDescriptorProto f;
    ASSERT_TRUE(f.ParseFromString(bytes));
    files.insert(f.name());
  }
  EXPECT_TRUE(files.count("google/protobuf/wrappers.proto"));

  // A method name works as a symbol too; a file by name; errors are
  // NOT_FOUND in the response, the stream stays open.
  req.set_file_containing_symbol("vopt.v1.ViewOptimiser.BestView");
  ASSERT_TRUE(stream->Write(req));
  ASSERT_TRUE(stream->Read(&resp));
  EXPECT_TRUE(resp.has_file_descriptor_response()) << resp.DebugString();
  req.set_file_by_filename("grpc/health/v1/health.proto");
  ASSERT_TRUE(stream->Write(req));
  ASSERT_TRUE(stream->Read(&resp));
  EXPECT_TRUE(resp.has_file_descriptor_response()) << resp.DebugString();
  req.set_file_containing_symbol("no.such.Symbol");
  ASSERT_TRUE(stream->Write(req));
  ASSERT_TRUE(stream->Read(&resp));
  ASSERT_TRUE(resp.has_error_response());
  EXPECT_EQ(resp.error_response().error_code(), static_cast<int>(grpc::StatusCode::NOT_FOUND));
  req.set_all_extension_numbers_of_type("vopt.v1.Pose");
  ASSERT_TRUE(stream->Write(req));
  ASSERT_TRUE(stream->Read(&resp));
  ASSERT_TRUE(resp.has_all_extension_numbers_response()) << resp.DebugString();
  EXPECT_EQ(resp.all_extension_numbers_response().base_type_name(), "vopt.v1.Pose");
  EXPECT_EQ(resp.all_extension_numbers_response().extension_number_size(), 0);
  auto* ext = req.mutable_file_containing_extension();
  ext->set_containing_type("vopt.v1.Pose");
  ext->set_extension_number(100);
  ASSERT_TRUE(stream->Write(req));
  ASSERT_TRUE(stream->Read(&resp));
  ASSERT_TRUE(resp.has_error_response());
  EXPECT_EQ(resp.error_response().error_code(), static_cast<int>(grpc::StatusCode::NOT_FOUND));
  stream->WritesDone();
  EXPECT_TRUE(stream->Finish().ok());
  server->Drain();
}

// One list_services over `method` (v1 or v1alpha: the same messages on the
// wire), with `token` unless empty: the services listed, or the status the
// stream ended with.
struct Listed {
  grpc::Status status;
  std::set<std::string> services;
};

Listed ListServices(const std::shared_ptr<grpc::Channel>& ch, const char* method, const std::string& token) {
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + 10s);
  if (!token.empty()) ctx.AddMetadata("authorization", "Bearer " + token);
  auto stream = std::unique_ptr<grpc::ClientReaderWriter<rpb::ServerReflectionRequest, rpb::ServerReflectionResponse>>(
      grpc::internal::ClientReaderWriterFactory<rpb::ServerReflectionRequest, rpb::ServerReflectionResponse>::Create(
          ch.get(), grpc::internal::RpcMethod(method, grpc::internal::RpcMethod::BIDI_STREAMING), &ctx));
  rpb::ServerReflectionRequest req;
  req.set_list_services("");
  Listed out;
  rpb::ServerReflectionResponse resp;
  if (stream->Write(req) && stream->Read(&resp)) {
    for (const auto& s : resp.list_services_response().service()) out.services.insert(s.name());
  }
  stream->WritesDone();
  out.status = stream->Finish();
  return out;
}

constexpr const char* kReflectV1 = "/grpc.reflection.v1.ServerReflection/ServerReflectionInfo";
constexpr const char* kReflectV1Alpha = "/grpc.reflection.v1alpha.ServerReflection/ServerReflectionInfo";

TEST(ReflectionV1Test, BothVersionsListWithoutTokenConfigured) {
  ServerOptions o = MetricsOptions();
  o.metrics_listen.clear();
  auto started = Server::Start(o);
  ASSERT_TRUE(started.ok());
  auto ch = grpc::CreateChannel((*started)->address(), grpc::InsecureChannelCredentials());
  for (const char* method : {kReflectV1, kReflectV1Alpha}) {
    const Listed l = ListServices(ch, method, "");
    EXPECT_TRUE(l.status.ok()) << method << ": " << l.status.error_message();
    EXPECT_TRUE(l.services.count("vopt.v1.ViewOptimiser")) << method;
    EXPECT_TRUE(l.services.count("grpc.reflection.v1alpha.ServerReflection")) << method;
  }
  (*started)->Drain();
}

TEST(ReflectionV1Test, NeedsTheTokenWhenOneIsSet) {
  ServerOptions o = MetricsOptions();
  o.metrics_listen.clear();
  o.auth_token = "reflect-s3cret";
  auto started = Server::Start(o);
  ASSERT_TRUE(started.ok());
  auto ch = grpc::CreateChannel((*started)->address(), grpc::InsecureChannelCredentials());
  for (const char* method : {kReflectV1, kReflectV1Alpha}) {
    const Listed none = ListServices(ch, method, "");
    EXPECT_EQ(none.status.error_code(), grpc::StatusCode::UNAUTHENTICATED) << method;
    EXPECT_TRUE(none.services.empty()) << method;  // nothing listed before the refusal
    const Listed wrong = ListServices(ch, method, "reflect-s3creX");
    EXPECT_EQ(wrong.status.error_code(), grpc::StatusCode::UNAUTHENTICATED) << method;
    EXPECT_EQ(wrong.status.error_message().find("reflect-s3cre"), std::string::npos);  // never echoed
    const Listed right = ListServices(ch, method, "reflect-s3cret");
    EXPECT_TRUE(right.status.ok()) << method << ": " << right.status.error_message();
    EXPECT_TRUE(right.services.count("vopt.v1.ViewOptimiser")) << method;
  }
  (*started)->Drain();
}

// ------------------------------------------------------------ steering quality

// Issue 38 item 14: the steering-quality series of each scene, scraped
// against what two watchers received: the latest MI, the move, basin
// switches, searches skipped (identical push, min_change), the search's
// noise and margin, and the poses published (per scene, once per watcher).
// The metrics' observer is no watcher: a watched-mode scene with no watcher
// still does not search.
TEST(MetricsTest, SteeringQualitySeriesPerScene) {
  auto started = Server::Start(MetricsOptions());
  ASSERT_TRUE(started.ok()) << started.status().ToString();
  auto& server = *started;
  const int port = server->metrics_port();
  auto c = Connect(*server);
  SceneSettings s = vopt::testing::SmallScene();  // kWhenWatched: searches while watched
  s.steering.min_change = 0.2;
  ASSERT_TRUE(c->CreateScene("steer", s).ok());

  Scrape fresh(port);
  ASSERT_TRUE(fresh.ok());
  for (const char* name : {"vopt_steering_poses_total", "vopt_steering_poses_published_total",
                           "vopt_steering_basin_switches_total", "vopt_steering_moved_degrees_total"}) {
    EXPECT_EQ(fresh.Value(name, {{"scene", "steer"}}), 0) << name;
  }
  for (const char* reason : {"identical", "min_change"}) {
    EXPECT_EQ(fresh.Value("vopt_steering_skipped_searches_total", {{"scene", "steer"}, {"reason", reason}}), 0)
        << reason;
  }
  for (const char* name : {"vopt_steering_mi_bits", "vopt_steering_moved_degrees", "vopt_steering_noise_bits",
                           "vopt_steering_margin_bits", "vopt_steering_range_bits"}) {
    const auto v = fresh.Get(name, {{"scene", "steer"}});
    ASSERT_TRUE(v) << name << " missing: " << fresh.raw().substr(0, 2000);
    EXPECT_TRUE(std::isnan(*v)) << name << " before the first pose: " << *v;
  }

  // No watcher: a watched-mode scene does not search, the observer notwithstanding.
  const auto v0 = TestVolume(20);
  ASSERT_TRUE(c->PushTimestep("steer", 0, v0.data.data(), DataType::kF32, {v0.nx, v0.ny, v0.nz}).ok());
  std::this_thread::sleep_for(200ms);
  Scrape unwatched(port);
  EXPECT_EQ(unwatched.Value("vopt_steering_poses_total", {{"scene", "steer"}}), 0);
  EXPECT_EQ(unwatched.Value("vopt_watchers"), 0);
  auto stats = c->GetStats();
  ASSERT_TRUE(stats.ok());
  EXPECT_EQ(stats->watchers, 0) << "the metrics' observer is not a watcher";

  // Two watchers.
  std::mutex mu;
  std::vector<vopt::client::SteeringPose> a_poses;
  int b_count = 0;
  auto a = c->StartWatch("steer", [&](const vopt::client::SteeringPose& p) {
    std::lock_guard<std::mutex> lock(mu);
    a_poses.push_back(p);
  });
  auto b = c->StartWatch("steer", [&](const vopt::client::SteeringPose&) {
    std::lock_guard<std::mutex> lock(mu);
    ++b_count;
  });
  double watchers = 0;
  for (int i = 0; i < 500 && watchers != 2; ++i) {
    watchers = Scrape(port).Value("vopt_watchers");
    if (watchers != 2) std::this_thread::sleep_for(10ms);
  }
  ASSERT_EQ(watchers, 2);
  auto wait_for = [&](size_t n) {
    for (int i = 0; i < 3000; ++i) {
      {
        std::lock_guard<std::mutex> lock(mu);
        if (a_poses.size() >= n && b_count >= static_cast<int>(n)) return true;
      }
      std::this_thread::sleep_for(10ms);
    }
    return false;
  };
  // Step 0, landed unwatched: the watchers' arrival searches it (the first
  // pose). Step 1: the same data (identical). Step 2: nearly the same values
  // (min_change). Step 3: other values (a warm search).
  ASSERT_TRUE(wait_for(1)) << "the watchers' arrival did not search step 0";
  auto v3 = v0, v4 = v0;
  for (size_t i = 0; i < v3.data.size(); ++i) {
    v3.data[i] += 1e-6f * static_cast<float>(i % 7);
    v4.data[i] = 1.0f - v0.data[i] * v0.data[i] + 0.3f * static_cast<float>((i * 37) % 11) / 11.0f;
  }
  const vopt::engine::Volume* steps[] = {&v0, &v3, &v4};
  for (int k = 0; k < 3; ++k) {
    const auto& v = *steps[k];
    ASSERT_TRUE(c->PushTimestep("steer", k + 1, v.data.data(), DataType::kF32, {v.nx, v.ny, v.nz}).ok()) << k;
    ASSERT_TRUE(wait_for(static_cast<size_t>(k + 2))) << "step " << k + 1 << " never reached both watchers";
  }
  std::vector<vopt::client::SteeringPose> got;
  {
    std::lock_guard<std::mutex> lock(mu);
    got = a_poses;
  }
  ASSERT_EQ(got.size(), 4u);
  for (const auto& p : got) ASSERT_TRUE(p.move) << p.step;
  ASSERT_TRUE(got[0].move->searched);
  ASSERT_FALSE(got[1].move->searched) << got[1].move->reason;
  ASSERT_FALSE(got[2].move->searched) << got[2].move->reason;
  ASSERT_TRUE(got[3].move->searched) << got[3].move->reason;
  double moved = 0;
  int switches = 0;
  for (const auto& p : got) {
    moved += p.move->moved_deg;
    switches += p.move->switched_basin ? 1 : 0;
  }

  Scrape sc(port);
  ASSERT_TRUE(sc.ok());
  const L scene = {{"scene", "steer"}};
  EXPECT_EQ(sc.Value("vopt_steering_poses_total", scene), 4);
  EXPECT_EQ(sc.Value("vopt_steering_poses_published_total", scene), 8) << "4 poses, 2 watchers";
  EXPECT_EQ(sc.Value("vopt_steering_skipped_searches_total", {{"scene", "steer"}, {"reason", "identical"}}), 1);
  EXPECT_EQ(sc.Value("vopt_steering_skipped_searches_total", {{"scene", "steer"}, {"reason", "min_change"}}), 1);
  EXPECT_EQ(sc.Value("vopt_steering_basin_switches_total", scene), switches);
  EXPECT_NEAR(sc.Value("vopt_steering_moved_degrees_total", scene), moved, 1e-6 * (1 + moved));
  const auto& last = got.back();
  EXPECT_NEAR(sc.Value("vopt_steering_mi_bits", scene), last.mi_bits, 1e-9);
  EXPECT_NEAR(sc.Value("vopt_steering_moved_degrees", scene), last.move->moved_deg, 1e-9);
  EXPECT_NEAR(sc.Value("vopt_steering_noise_bits", scene), last.noise_bits, 1e-9);
  EXPECT_NEAR(sc.Value("vopt_steering_range_bits", scene), last.move->range_bits, 1e-9);
  const auto margin = sc.Get("vopt_steering_margin_bits", scene);
  ASSERT_TRUE(margin);
  if (last.margin_bits) {
    EXPECT_NEAR(*margin, *last.margin_bits, 1e-9);
  } else {
    EXPECT_TRUE(std::isnan(*margin)) << *margin;
  }
  EXPECT_GT(last.mi_bits, 0);

  // An explicit BestView records a steering pose too; watchers do not get it.
  auto best = c->BestView("steer");
  ASSERT_TRUE(best.ok()) << best.status().ToString();
  Scrape after(port);
  EXPECT_EQ(after.Value("vopt_steering_poses_total", scene), 5);
  EXPECT_EQ(after.Value("vopt_steering_poses_published_total", scene), 8);
  EXPECT_NEAR(after.Value("vopt_steering_mi_bits", scene), best->best.mi.mi_bits, 1e-9);

  a->Stop();
  b->Stop();
  ASSERT_TRUE(c->DeleteScene("steer").ok());
  Scrape gone(port);
  EXPECT_FALSE(gone.AnyWithLabel("scene", "steer")) << "a deleted scene's steering series are removed";
  server->Drain();
}

}  // namespace
