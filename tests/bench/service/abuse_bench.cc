// Load and abuse (issue 36, "No client can take the server from the
// others"; docs/reliability.md "Fair shares"): cases run one after another
// against a real vopt-server (in-process on the CPU engine, or the
// executable given with --server-bin), each client its own --acl token (so
// its own share). Per case: the other clients' EvaluateView latency
// (p50/p99) against the same query alone, the server's peak RSS, the calls
// refused (RESOURCE_EXHAUSTED) and the errors (anything else unexpected).
//
//   header     8 streams each sending only the header of a 1024^3 f32
//              timestep (4 GiB), then nothing, while a client evaluates;
//   queue      one client sends 16 BestViews of 10^5 scan views; another
//              client evaluates another scene;
//   render     one client renders 4096^2 (--render) of one scene; another
//              client evaluates another scene (the render lends the engine
//              between slabs of rows: engine::EvalControl::yield);
//   view       one client evaluates one view of a scene configured at
//              --render^2; another client evaluates another scene (the
//              view lends the engine between passes of its tiles);
//   mix        48 clients (--clients) for 20 s (--mix-seconds) over four
//              scenes: 20 % pushes, 50 % EvaluateView of 3 poses, 30 %
//              BestView; the evals' latency against one client's alone.
//
//   abuse_bench [--seconds 4] [--mix-seconds 20] [--clients 48] [--render 4096] [--threads 2]
//               [--cases header,queue,render,view,mix] [--server-bin PATH]
#include <grpcpp/grpcpp.h>
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <memory>
#include <mutex>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "../server/src/auth.h"
#include "server_process.h"
#include "synthetic.h"
#include "vopt/client/client.h"
#include "vopt/server/server.h"
#include "vopt/v1/view_optimiser.grpc.pb.h"

namespace {

using Clock = std::chrono::steady_clock;
using vopt::client::Client;
using vopt::engine::StatusCode;

double MsSince(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

double Quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<size_t>(q * static_cast<double>(v.size())))];
}

struct Options {
  double seconds = 4, mix_seconds = 20;
  int clients = 48, render = 4096, threads = 2;
  std::string cases = "header,queue,render,view,mix", server_bin;
};

// Latencies and outcomes of one client's calls (thread-safe).
struct Tally {
  std::mutex mu;
  std::vector<double> ms;
  int refused = 0, errors = 0;
  std::string first_error;
  void Add(const vopt::engine::Status& s, double t) {
    std::lock_guard<std::mutex> lock(mu);
    if (s.ok()) {
      ms.push_back(t);
    } else if (s.code() == StatusCode::kResourceExhausted) {
      ++refused;
    } else {
      if (errors++ == 0) first_error = s.ToString();
    }
  }
};

struct Row {
  std::string name;
  double solo_p50 = 0, solo_p99 = 0, p50 = 0, p99 = 0, max = 0;
  size_t evals = 0;
  double rss_mb = 0;
  int refused = 0, errors = 0;
  std::string note;
};

// The server under test: in-process, or --server-bin as a child process.
class Target {
 public:
  bool Start(const Options& o, const std::vector<std::string>& tokens) {
    std::string acl;
    for (const auto& t : tokens) acl += vopt::server::Sha256Hex(t) + " * all\n";
    if (o.server_bin.empty()) {
      vopt::server::ServerOptions so;
      so.listen = "127.0.0.1:0";
      so.engine = vopt::engine::EngineKind::kCpu;
      so.engine_options.threads = o.threads;
      so.acl_text = acl;
      auto s = vopt::server::Server::Start(so);
      if (!s.ok()) return Fail(s.status().ToString());
      server_ = std::move(s).value();
      address_ = server_->address();
      return true;
    }
    dir_ = std::filesystem::temp_directory_path() / ("vopt_abuse_" + std::to_string(getpid()));
    std::filesystem::create_directories(dir_);
    std::ofstream(dir_ / "acl.txt") << acl;
    std::string error;
    if (!process_.Start(o.server_bin,
                        {"--listen", "127.0.0.1:0", "--engine", "cpu", "--engine-threads", std::to_string(o.threads),
                         "--acl", (dir_ / "acl.txt").string(), "--port-file", (dir_ / "address").string()},
                        (dir_ / "server.log").string(), &error)) {
      return Fail(error);
    }
    address_ = process_.WaitForAddress((dir_ / "address").string(), std::chrono::seconds(20));
    return !address_.empty() || Fail("the server did not start: " + (dir_ / "server.log").string());
  }
  ~Target() {
    process_.Kill();
    server_.reset();
    if (!dir_.empty()) std::filesystem::remove_all(dir_);
  }
  const std::string& address() const { return address_; }
  // The server's resident set: this process's when in-process (its
  // clients' buffers included), else the child's.
  double RssMb() const {
    const std::string path = server_ ? "/proc/self/status" : "/proc/" + std::to_string(process_.pid()) + "/status";
    std::ifstream in(path);
    std::string line;
    while (std::getline(in, line)) {
      if (line.rfind("VmRSS:", 0) == 0) return std::stod(line.substr(6)) / 1024.0;
    }
    return 0;
  }

 private:
  static bool Fail(const std::string& why) {
    std::fprintf(stderr, "abuse_bench: %s\n", why.c_str());
    return false;
  }
  std::unique_ptr<vopt::server::Server> server_;
  vopt::testing::ServerProcess process_;
  std::filesystem::path dir_;
  std::string address_;
};

std::unique_ptr<Client> Connect(const std::string& address, const std::string& token,
                                std::chrono::milliseconds deadline = std::chrono::seconds(60)) {
  vopt::client::ClientOptions o;
  o.address = address;
  o.token = token;
  o.deadline = deadline;
  o.push_resumes = 0;
  auto c = Client::Connect(o);
  if (!c.ok()) {
    std::fprintf(stderr, "abuse_bench: connect: %s\n", c.status().ToString().c_str());
    std::exit(1);
  }
  return std::move(c).value();
}

// Samples the server's RSS until destroyed; peak() the largest seen.
class RssPeak {
 public:
  explicit RssPeak(const Target& t) : thread_([this, &t] {
    while (!stop_) {
      peak_ = std::max(peak_.load(), t.RssMb());
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
  }) {}
  ~RssPeak() { Stop(); }
  double Stop() {
    stop_ = true;
    if (thread_.joinable()) thread_.join();
    return peak_;
  }

 private:
  std::atomic<bool> stop_{false};
  std::atomic<double> peak_{0};
  std::thread thread_;
};

// A client that evaluates `poses` fresh poses (never cached: every call of
// this function draws its own) of `scene`, one call after another, while
// `run` says so.
void Evaluate(Client& c, const std::string& scene, int poses, const std::function<bool()>& run, Tally* tally) {
  static std::atomic<uint64_t> seeds{1};
  std::mt19937_64 rng(seeds++);
  std::uniform_real_distribution<double> theta(0, 6.28), phi(-1.4, 1.4);
  while (run()) {
    std::vector<vopt::engine::Pose> p;
    for (int i = 0; i < poses; ++i) p.push_back({theta(rng), phi(rng)});
    const auto t0 = Clock::now();
    auto r = c.EvaluateViews(scene, p);
    tally->Add(r.status(), MsSince(t0));
  }
}

// The same client's evaluations alone: p50 and p99.
std::pair<double, double> Solo(Client& c, const std::string& scene, int poses, double seconds) {
  Tally t;
  const auto until = Clock::now() + std::chrono::milliseconds(static_cast<int>(seconds * 1000));
  Evaluate(c, scene, poses, [&] { return Clock::now() < until; }, &t);
  return {Quantile(t.ms, 0.5), Quantile(t.ms, 0.99)};
}

vopt::client::SceneSettings Quiet() {
  vopt::client::SceneSettings s;
  s.camera.width = s.camera.height = 32;
  s.metric.value_bins = 64;
  s.optimiser.max_evals = 16;
  s.optimiser.coarse_views = 8;
  s.optimiser.plane_views = 0;
  s.optimiser.starts = 1;
  s.optimiser.evals_per_start = 0;
  s.optimiser.prune_rounds = 0;
  s.optimiser.polish_evals = 0;
  s.auto_search = vopt::model::AutoSearch::kNever;
  return s;
}

void Push(Client& c, const std::string& scene, int64_t step, const vopt::engine::Volume& v) {
  vopt::client::PushOptions replace;
  replace.replace = true;
  auto r = c.PushTimestep(scene, step, v.data.data(), vopt::engine::DataType::kF32, {v.nx, v.ny, v.nz}, {}, {},
                          replace);
  if (!r.ok()) {
    std::fprintf(stderr, "abuse_bench: push to %s: %s\n", scene.c_str(), r.status().ToString().c_str());
    std::exit(1);
  }
}

// The probe client's evaluations of scene "eval" while `load` runs (it
// returns when the load is over), after `setup` (the load started); the
// row's latencies, RSS and counts.
Row Probe(const Target& target, Client& probe, const std::string& name, std::pair<double, double> solo,
          const std::function<void()>& load, const std::function<void()>& setup = [] {}) {
  Row row;
  row.name = name;
  row.solo_p50 = solo.first;
  row.solo_p99 = solo.second;
  Tally t;
  std::atomic<bool> done{false};
  RssPeak rss(target);
  setup();
  std::thread eval([&] { Evaluate(probe, "eval", 1, [&] { return !done; }, &t); });
  load();
  done = true;
  eval.join();
  row.rss_mb = rss.Stop();
  row.p50 = Quantile(t.ms, 0.5);
  row.p99 = Quantile(t.ms, 0.99);
  row.max = Quantile(t.ms, 1.0);
  row.evals = t.ms.size();
  row.refused = t.refused;
  row.errors = t.errors;
  if (t.errors > 0) row.note = "probe: " + t.first_error + "; ";
  return row;
}

// 8 streams (clients h0..h7) each send the header of a 4 GiB f32 timestep.
Row HeaderCase(const Options& o, const Target& target, Client& probe, std::pair<double, double> solo) {
  int refused = 0, ended = 0, other = 0;
  Row row = Probe(target, probe, "8 header-only pushes of 1024^3 f32", solo, [&] {
    std::vector<std::thread> streams;
    std::mutex mu;
    auto stub = vopt::v1::ViewOptimiser::NewStub(
        grpc::CreateChannel(target.address(), grpc::InsecureChannelCredentials()));
    for (int i = 0; i < 8; ++i) {
      streams.emplace_back([&, i] {
        grpc::ClientContext ctx;
        ctx.AddMetadata("authorization", "Bearer h" + std::to_string(i));
        ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(20));
        vopt::v1::PushTimestepResponse resp;
        auto w = stub->PushTimestep(&ctx, &resp);
        vopt::v1::PushTimestepRequest m;
        auto* h = m.mutable_header();
        h->set_scene("big" + std::to_string(i));
        h->set_step(1);
        h->set_nx(1024), h->set_ny(1024), h->set_nz(1024);
        h->set_dtype(vopt::v1::DATA_TYPE_F32);
        h->set_total_bytes(uint64_t{4} << 30);
        w->Write(m);
        const grpc::Status s = w->Finish();  // refused at once, or cancelled once idle
        std::lock_guard<std::mutex> lock(mu);
        if (s.error_code() == grpc::StatusCode::RESOURCE_EXHAUSTED) ++refused;
        else if (s.error_code() == grpc::StatusCode::CANCELLED) ++ended;
        else ++other;
      });
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(static_cast<int>(o.seconds * 1000)));
    for (auto& s : streams) s.join();  // the admitted ones end at the push idle timeout
  });
  row.refused += refused;
  row.errors += other;
  row.note += std::to_string(refused) + " of 8 streams refused, " + std::to_string(ended) +
              " ended by the idle timeout";
  return row;
}

// Client q0 sends 16 BestViews of 10^5 scan views to scene "long".
Row QueueCase(const Options& o, const Target& target, Client& probe, std::pair<double, double> solo) {
  const auto span = std::chrono::milliseconds(static_cast<int>(o.seconds * 1000));
  auto greedy = Connect(target.address(), "q0", span);
  Tally mine;
  std::vector<std::thread> queries;
  auto setup = [&] {  // the greedy client's queue fills before the other client comes
    vopt::client::BestViewRequest slow;
    slow.options.coarse_views = 100000;
    slow.warm_start = false;
    slow.include_views = false;
    for (int i = 0; i < 16; ++i) {
      queries.emplace_back([&, slow] {
        const auto t0 = Clock::now();
        auto r = greedy->BestView("long", slow);
        mine.Add(r.status(), MsSince(t0));
      });
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
  };
  Row row = Probe(
      target, probe, "1 client's 16 long BestViews, another client's evals", solo,
      [&] {
        for (auto& q : queries) q.join();  // refused at once, or past their deadline
      },
      setup);
  row.note += "greedy client: " + std::to_string(mine.refused) + " of 16 refused, " +
              std::to_string(mine.errors) + " ended at its " + std::to_string(static_cast<int>(o.seconds)) +
              " s deadline";
  return row;
}

// Client r0 makes one long call (`call`, on its own client: what, e.g.
// "render"), 200 ms after the probe starts, while the probe evaluates.
Row OneLongCall(const Target& target, Client& probe, std::pair<double, double> solo, const std::string& name,
                const std::string& what, const std::function<vopt::engine::Status(Client&)>& call) {
  auto caller = Connect(target.address(), "r0", std::chrono::seconds(300));
  std::string outcome;
  Row row = Probe(target, probe, name, solo, [&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    const auto t0 = Clock::now();
    const vopt::engine::Status st = call(*caller);
    char b[160];
    std::snprintf(b, sizeof b, "%s %s in %.0f ms", what.c_str(), st.ok() ? "answered" : st.ToString().c_str(),
                  MsSince(t0));
    outcome = b;
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
  });
  row.note += outcome;
  return row;
}

// Client r0 renders one view of scene "render" at --render^2.
Row RenderCase(const Options& o, const Target& target, Client& probe, std::pair<double, double> solo) {
  return OneLongCall(target, probe, solo, "a " + std::to_string(o.render) + "^2 RenderView, another scene's evals",
                     "render", [&](Client& c) { return c.RenderView("render", {0.4, 0.3}, o.render, o.render).status(); });
}

// Client r0 evaluates one view of scene "bigview" (--render^2).
Row ViewCase(const Options& o, const Target& target, Client& probe, std::pair<double, double> solo) {
  return OneLongCall(target, probe, solo, "one " + std::to_string(o.render) + "^2 view, another scene's evals",
                     "view", [](Client& c) { return c.EvaluateViews("bigview", {{0.4, 0.3}}).status(); });
}

// --clients clients over scenes mix0..mix3: 20 % pushes, 50 % evals of 3
// poses (measured), 30 % BestViews.
Row MixCase(const Options& o, const Target& target, const std::vector<vopt::engine::Volume>& volumes,
            std::pair<double, double> solo) {
  Row row;
  row.name = std::to_string(o.clients) + "-client mix (20 % pushes), " + std::to_string(static_cast<int>(o.mix_seconds)) +
             " s";
  row.solo_p50 = solo.first;
  row.solo_p99 = solo.second;
  Tally evals, others;
  std::atomic<int> pushes{0};
  RssPeak rss(target);
  const auto until = Clock::now() + std::chrono::milliseconds(static_cast<int>(o.mix_seconds * 1000));
  std::vector<std::thread> clients;
  for (int i = 0; i < o.clients; ++i) {
    clients.emplace_back([&, i] {
      auto c = Connect(target.address(), "m" + std::to_string(i));
      std::mt19937_64 rng(1000003 + i);
      std::uniform_real_distribution<double> u(0, 1), theta(0, 6.28), phi(-1.4, 1.4);
      int64_t step = 1000;
      while (Clock::now() < until) {
        const std::string scene = "mix" + std::to_string(rng() % 4);
        const double pick = u(rng);
        const auto t0 = Clock::now();
        if (pick < 0.2) {
          const auto& v = volumes[rng() % volumes.size()];
          vopt::client::PushOptions replace;
          replace.replace = true;  // the clients' steps interleave
          auto r = c->PushTimestep(scene, ++step, v.data.data(), vopt::engine::DataType::kF32, {v.nx, v.ny, v.nz},
                                   {}, {}, replace);
          others.Add(r.status(), MsSince(t0));
          if (r.ok()) ++pushes;
        } else if (pick < 0.7) {
          auto r = c->EvaluateViews(scene, {{theta(rng), phi(rng)}, {theta(rng), phi(rng)}, {theta(rng), phi(rng)}});
          evals.Add(r.status(), MsSince(t0));
        } else {
          vopt::client::BestViewRequest b;
          b.warm_start = false;
          b.include_views = false;
          others.Add(c->BestView(scene, b).status(), MsSince(t0));
        }
      }
    });
  }
  for (auto& c : clients) c.join();
  row.rss_mb = rss.Stop();
  row.p50 = Quantile(evals.ms, 0.5);
  row.p99 = Quantile(evals.ms, 0.99);
  row.max = Quantile(evals.ms, 1.0);
  row.evals = evals.ms.size();
  row.refused = evals.refused + others.refused;
  row.errors = evals.errors + others.errors;
  row.note = std::to_string(pushes.load()) + " pushes landed; " + std::to_string(others.ms.size() - pushes.load()) +
             " BestViews answered; evals of 3 poses";
  if (row.errors > 0) row.note += "; first error: " + (evals.errors ? evals.first_error : others.first_error);
  return row;
}

void Print(const std::vector<Row>& rows) {
  std::printf("\n| case | solo eval p50 / p99 (ms) | eval p50 / p99 / max under it (ms) | p99 / solo p99 | evals | "
              "peak RSS (MB) | refused | errors | notes |\n|---|---:|---:|---:|---:|---:|---:|---:|---|\n");
  for (const auto& r : rows) {
    std::printf("| %s | %.2f / %.2f | %.2f / %.2f / %.0f | %.1f | %zu | %.0f | %d | %d | %s |\n", r.name.c_str(),
                r.solo_p50, r.solo_p99, r.p50, r.p99, r.max, r.solo_p99 > 0 ? r.p99 / r.solo_p99 : 0.0, r.evals,
                r.rss_mb, r.refused, r.errors, r.note.c_str());
  }
}

Options Parse(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "abuse_bench: %s needs a value\n", a.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    auto number = [&](double lo) {
      const std::string v = value();
      char* end = nullptr;
      const double d = std::strtod(v.c_str(), &end);
      if (end == v.c_str() || *end != '\0' || !(d >= lo)) {
        std::fprintf(stderr, "abuse_bench: %s '%s' invalid: must be a number >= %g\n", a.c_str(), v.c_str(), lo);
        std::exit(2);
      }
      return d;
    };
    if (a == "--seconds") o.seconds = number(0.5);
    else if (a == "--mix-seconds") o.mix_seconds = number(0.5);
    else if (a == "--clients") o.clients = static_cast<int>(number(1));
    else if (a == "--render") o.render = static_cast<int>(number(1));
    else if (a == "--threads") o.threads = static_cast<int>(number(0));
    else if (a == "--cases") o.cases = value();
    else if (a == "--server-bin") o.server_bin = value();
    else {
      std::fprintf(stderr, "abuse_bench: unknown argument '%s' (see the comment at the top of abuse_bench.cc)\n",
                   a.c_str());
      std::exit(2);
    }
  }
  return o;
}

// Until no explicit query waits or runs (the last case's are gone).
void WaitIdle(Client& admin) {
  for (int i = 0; i < 3000; ++i) {
    auto st = admin.GetStats();
    if (st.ok() && st->queue_depth == 0) return;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
}

bool Wants(const Options& o, const std::string& c) { return ("," + o.cases + ",").find("," + c + ",") != std::string::npos; }

}  // namespace

int main(int argc, char** argv) {
  const Options o = Parse(argc, argv);
  spdlog::set_level(spdlog::level::warn);  // the in-process server's event lines
  std::vector<std::string> tokens = {"admin", "probe", "q0", "r0"};
  for (int i = 0; i < 8; ++i) tokens.push_back("h" + std::to_string(i));
  for (int i = 0; i < o.clients; ++i) tokens.push_back("m" + std::to_string(i));
  Target target;
  if (!target.Start(o, tokens)) return 1;
  auto admin = Connect(target.address(), "admin");
  auto probe = Connect(target.address(), "probe");
  std::vector<std::string> scenes = {"eval", "long", "render", "bigview", "mix0", "mix1", "mix2", "mix3"};
  for (int i = 0; i < 8; ++i) scenes.push_back("big" + std::to_string(i));
  const auto small = vopt::testing::MakeBlobs(24);
  for (const auto& s : scenes) {
    auto settings = Quiet();
    if (s == "bigview") settings.camera.width = settings.camera.height = o.render;
    auto r = admin->CreateScene(s, settings);
    if (!r.ok()) return std::fprintf(stderr, "abuse_bench: %s\n", r.status().ToString().c_str()), 1;
    const bool big = s == "render" || s == "bigview";
    if (s.rfind("big", 0) != 0 || s == "bigview") Push(*admin, s, 1, big ? vopt::testing::MakeBlobs(64) : small);
  }
  std::printf("abuse_bench: %s server, CPU engine, %d threads, %u cores; cases %s\n",
              o.server_bin.empty() ? "in-process" : o.server_bin.c_str(), o.threads,
              std::thread::hardware_concurrency(), o.cases.c_str());
  (void)Solo(*probe, "eval", 1, 0.3);  // warm
  const auto solo = Solo(*probe, "eval", 1, 1.5);
  const auto turn = Solo(*probe, "long", 8, 1.0);  // one engine turn of the long queries: 8 views
  std::printf("one engine turn (8 views at 32^2): p50 %.2f ms, p99 %.2f ms\n", turn.first, turn.second);
  std::vector<Row> rows;
  if (Wants(o, "header")) rows.push_back(HeaderCase(o, target, *probe, solo));
  WaitIdle(*admin);
  if (Wants(o, "queue")) rows.push_back(QueueCase(o, target, *probe, solo));
  WaitIdle(*admin);
  if (Wants(o, "render")) rows.push_back(RenderCase(o, target, *probe, solo));
  WaitIdle(*admin);
  if (Wants(o, "view")) rows.push_back(ViewCase(o, target, *probe, solo));
  WaitIdle(*admin);
  if (Wants(o, "mix")) {
    const auto mix_solo = Solo(*probe, "mix0", 3, 1.5);
    std::vector<vopt::engine::Volume> volumes = {vopt::testing::MakeBlobs(24), vopt::testing::MakeNoisy(24, 3)};
    rows.push_back(MixCase(o, target, volumes, mix_solo));
  }
  Print(rows);
  return 0;
}
