// Service tests: tokens, health, ACLs, the async pusher, TLS and mutual
// TLS, unix sockets.
#include "service_test_prelude.h"
#include "vopt/core/scene_settings.h"

namespace {

TEST(ServiceTest, TokenEnforced) {
  ServerOptions o = LoopbackOptions();
  o.auth_token = "s3cret-token";
  auto server = StartServer(o);
  auto none = Connect(*server, "");
  auto wrong = Connect(*server, "s3cret-tokeX");
  auto right = Connect(*server, "s3cret-token");
  EXPECT_EQ(none->ListScenes().status().code(), StatusCode::kUnauthenticated);
  EXPECT_EQ(wrong->ListScenes().status().code(), StatusCode::kUnauthenticated);
  const Volume v = TestVolume(12);
  EXPECT_EQ(none->PushTimestep("x", 0, v.data.data(), DataType::kF32, DimsOf(v)).status().code(),
            StatusCode::kUnauthenticated);
  EXPECT_EQ(none->WatchBestView("x", [](const auto&) { return false; }).code(), StatusCode::kUnauthenticated);
  ASSERT_TRUE(right->CreateScene("x", SmallScene()).ok());
  EXPECT_TRUE(right->ListScenes().ok());
  EXPECT_TRUE(none->CheckHealth().ok());  // probes need no token
}

// A health call with `token` (none when empty): Check's status and, OK, the
// serving status.
std::pair<grpc::Status, int> CheckHealthRaw(const Server& server, const std::string& token,
                                            const std::string& service = "") {
  auto stub = grpc::health::v1::Health::NewStub(grpc::CreateChannel(server.address(), grpc::InsecureChannelCredentials()));
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + 10s);
  if (!token.empty()) ctx.AddMetadata("authorization", "Bearer " + token);
  grpc::health::v1::HealthCheckRequest req;
  req.set_service(service);
  grpc::health::v1::HealthCheckResponse resp;
  grpc::Status s = stub->Check(&ctx, req, &resp);
  return {s, static_cast<int>(resp.status())};
}

TEST(ServiceTest, HealthOpenByDefaultWithToken) {
  ServerOptions o = LoopbackOptions();
  o.auth_token = "s3cret-token";
  auto server = StartServer(o);
  const auto [status, serving] = CheckHealthRaw(*server, "");
  EXPECT_TRUE(status.ok()) << status.error_message();
  EXPECT_EQ(serving, grpc::health::v1::HealthCheckResponse::SERVING);
  EXPECT_TRUE(CheckHealthRaw(*server, "", "vopt.v1.ViewOptimiser").first.ok());
}

TEST(ServiceTest, HealthBehindTokenWithoutOpenHealth) {
  ServerOptions o = LoopbackOptions();
  o.auth_token = "s3cret-token";
  o.open_health = false;
  auto server = StartServer(o);
  EXPECT_EQ(CheckHealthRaw(*server, "").first.error_code(), grpc::StatusCode::UNAUTHENTICATED);
  EXPECT_EQ(CheckHealthRaw(*server, "wrong").first.error_code(), grpc::StatusCode::UNAUTHENTICATED);
  auto [status, serving] = CheckHealthRaw(*server, "s3cret-token");
  EXPECT_TRUE(status.ok()) << status.error_message();
  EXPECT_EQ(serving, grpc::health::v1::HealthCheckResponse::SERVING);
  EXPECT_TRUE(CheckHealthRaw(*server, "s3cret-token", "vopt.v1.ViewOptimiser").first.ok());
  EXPECT_EQ(CheckHealthRaw(*server, "s3cret-token", "no.Such").first.error_code(), grpc::StatusCode::NOT_FOUND);
  EXPECT_TRUE(Connect(*server, "s3cret-token")->CheckHealth().ok());  // the client library sends its token
  EXPECT_FALSE(Connect(*server, "")->CheckHealth().ok());

  // Watch: refused without the token; with it, SERVING then NOT_SERVING on
  // drain, then the stream ends.
  auto stub = grpc::health::v1::Health::NewStub(grpc::CreateChannel(server->address(), grpc::InsecureChannelCredentials()));
  grpc::health::v1::HealthCheckRequest req;
  grpc::health::v1::HealthCheckResponse resp;
  {
    grpc::ClientContext ctx;
    ctx.set_deadline(std::chrono::system_clock::now() + 10s);
    auto w = stub->Watch(&ctx, req);
    EXPECT_FALSE(w->Read(&resp));
    EXPECT_EQ(w->Finish().error_code(), grpc::StatusCode::UNAUTHENTICATED);
  }
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + 20s);
  ctx.AddMetadata("authorization", "Bearer s3cret-token");
  auto w = stub->Watch(&ctx, req);
  ASSERT_TRUE(w->Read(&resp));
  EXPECT_EQ(resp.status(), grpc::health::v1::HealthCheckResponse::SERVING);
  std::thread drain([&] { server->Drain(); });
  std::vector<int> seen;
  while (w->Read(&resp)) seen.push_back(resp.status());
  drain.join();
  ASSERT_FALSE(seen.empty());
  EXPECT_EQ(seen.front(), grpc::health::v1::HealthCheckResponse::NOT_SERVING);
  EXPECT_NE(w->Finish().error_code(), grpc::StatusCode::DEADLINE_EXCEEDED);  // ended by the drain
}

TEST(ServiceTest, ControlBytesInNamesEscaped) {
  auto server = StartServer();
  auto c = Connect(*server);
  auto raw = [](const std::string& m) {
    return std::any_of(m.begin(), m.end(), [](char ch) {
      const auto u = static_cast<unsigned char>(ch);
      return u < 0x20 || u == 0x7f;
    });
  };
  for (const std::string name : {std::string("a\x1b[2Jb\r\x0b"), std::string(200, '\x1b')}) {
    auto created = c->CreateScene(name, SmallScene());
    ASSERT_FALSE(created.ok());
    EXPECT_EQ(created.status().code(), StatusCode::kInvalidArgument);
    EXPECT_FALSE(raw(created.status().message())) << created.status().message();
    EXPECT_NE(created.status().message().find("\\x1b"), std::string::npos) << created.status().message();
    auto got = c->GetScene(name);
    ASSERT_FALSE(got.ok());
    EXPECT_FALSE(raw(got.status().message())) << got.status().message();
  }
}

TEST(AuthTest, SameTokenAndBearer) {
  using vopt::server::SameToken;
  EXPECT_TRUE(SameToken("s3cret", "s3cret"));
  EXPECT_FALSE(SameToken("s3creX", "s3cret"));
  EXPECT_FALSE(SameToken("s3cre", "s3cret"));     // a prefix
  EXPECT_FALSE(SameToken("s3cret!", "s3cret"));   // longer
  EXPECT_FALSE(SameToken("", "s3cret"));
  EXPECT_FALSE(SameToken(std::string("s3cret\0", 7), "s3cret"));  // not cut at a NUL
  std::multimap<grpc::string_ref, grpc::string_ref> md;
  EXPECT_TRUE(vopt::server::CheckBearer(md, "").ok());  // no token configured
  EXPECT_EQ(vopt::server::CheckBearer(md, "s3cret").code(), StatusCode::kUnauthenticated);
  const std::string ok = "Bearer s3cret", no_scheme = "s3cret", wrong = "Bearer s3cre";
  md.emplace("authorization", no_scheme);
  EXPECT_EQ(vopt::server::CheckBearer(md, "s3cret").code(), StatusCode::kUnauthenticated);
  md.clear();
  md.emplace("authorization", wrong);
  const auto refused = vopt::server::CheckBearer(md, "s3cret");
  EXPECT_EQ(refused.code(), StatusCode::kUnauthenticated);
  EXPECT_EQ(refused.message().find("s3cre"), std::string::npos);  // never echoed
  md.clear();
  md.emplace("authorization", ok);
  EXPECT_TRUE(vopt::server::CheckBearer(md, "s3cret").ok());
}

// ------------------------------------------------------------ --acl

// An ACL line granting `token` (hashed as the file holds it).
std::string AclLine(const std::string& token, const std::string& pattern, const std::string& actions) {
  return vopt::server::Sha256Hex(token) + " " + pattern + " " + actions + "\n";
}

ServerOptions AclOptions() {
  ServerOptions o = LoopbackOptions();
  o.acl_source = "test.acl";
  o.acl_text = "# runs: push and query, no delete\n" + AclLine("runner", "run-*", "push,query") +
               "\n" + AclLine("admin", "*", "all") +  // blank line and comments skipped
               AclLine("viewer", "other-1", "query") + AclLine("viewer", "run-2", "query  # a second grant");
  return o;
}

TEST(AclTest, Sha256Hex) {
  EXPECT_EQ(vopt::server::Sha256Hex(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_EQ(vopt::server::Sha256Hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
}

TEST(AclTest, PushQueryDeletePerScene) {
  auto server = StartServer(AclOptions());
  ASSERT_TRUE(server);
  auto runner = Connect(*server, "runner");
  auto admin = Connect(*server, "admin");
  auto viewer = Connect(*server, "viewer");
  const Volume v = TestVolume(12);

  // run-*: create, push, query, update; never delete.
  ASSERT_TRUE(runner->CreateScene("run-1", SmallScene()).ok());
  Push(*runner, "run-1", 0, v);
  EXPECT_TRUE(runner->EvaluateView("run-1", {30, 20}).ok());
  EXPECT_TRUE(runner->GetScene("run-1").ok());
  EXPECT_TRUE(runner->UpdateScene("run-1", SmallScene()).ok());
  const auto no_delete = runner->DeleteScene("run-1");
  EXPECT_EQ(no_delete.code(), StatusCode::kPermissionDenied) << no_delete.ToString();
  EXPECT_NE(no_delete.message().find("delete scene 'run-1'"), std::string::npos) << no_delete.message();
  EXPECT_EQ(no_delete.message().find("runner"), std::string::npos);  // never the token

  // other-1: the admin makes it; the runner may do nothing there.
  ASSERT_TRUE(admin->CreateScene("other-1", SmallScene()).ok());
  Push(*admin, "other-1", 0, v);
  const auto no_create = runner->CreateScene("other-2", SmallScene());
  EXPECT_EQ(no_create.status().code(), StatusCode::kPermissionDenied);
  EXPECT_NE(no_create.status().message().find("push scene 'other-2'"), std::string::npos) << no_create.status().message();
  const auto no_push = runner->PushTimestep("other-1", 1, v.data.data(), DataType::kF32, DimsOf(v));
  EXPECT_EQ(no_push.status().code(), StatusCode::kPermissionDenied) << no_push.status().ToString();
  EXPECT_NE(no_push.status().message().find("push scene 'other-1'"), std::string::npos);
  const auto no_query = runner->EvaluateView("other-1", {30, 20});
  EXPECT_EQ(no_query.status().code(), StatusCode::kPermissionDenied);
  EXPECT_NE(no_query.status().message().find("query scene 'other-1'"), std::string::npos) << no_query.status().message();
  EXPECT_EQ(runner->GetScene("other-1").status().code(), StatusCode::kPermissionDenied);
  EXPECT_EQ(runner->BestView("other-1").status().code(), StatusCode::kPermissionDenied);
  EXPECT_EQ(runner->RenderView("other-1", {30, 20}).status().code(), StatusCode::kPermissionDenied);
  {  // on a thread: were it let in, the watch would wait for a pose
    auto watch = std::async(std::launch::async, [&] {
      return runner->WatchBestView("other-1", [](const auto&) { return false; });
    });
    if (watch.wait_for(10s) == std::future_status::ready) {
      EXPECT_EQ(watch.get().code(), StatusCode::kPermissionDenied);
    } else {
      ADD_FAILURE() << "WatchBestView on other-1 was let in";
      server->Drain();  // ends the watch
    }
  }
  // Denied before the scene is looked up: no telling whether it exists.
  EXPECT_EQ(runner->DeleteScene("no-such").code(), StatusCode::kPermissionDenied);

  // Query only: no push, no update.
  EXPECT_TRUE(viewer->EvaluateView("other-1", {30, 20}).ok());
  EXPECT_EQ(viewer->PushTimestep("other-1", 2, v.data.data(), DataType::kF32, DimsOf(v)).status().code(),
            StatusCode::kPermissionDenied);
  EXPECT_EQ(viewer->UpdateScene("other-1", SmallScene()).status().code(), StatusCode::kPermissionDenied);

  // ListScenes: only the scenes the token may query.
  auto names = [](Client& c) {
    std::vector<std::string> out;
    auto list = c.ListScenes();
    EXPECT_TRUE(list.ok()) << list.status().ToString();
    if (list.ok()) {
      for (const auto& s : *list) out.push_back(s.name);
    }
    std::sort(out.begin(), out.end());
    return out;
  };
  EXPECT_EQ(names(*runner), std::vector<std::string>{"run-1"});
  EXPECT_EQ(names(*viewer), std::vector<std::string>{"other-1"});
  EXPECT_EQ(names(*admin), (std::vector<std::string>{"other-1", "run-1"}));
  EXPECT_TRUE(runner->GetStats().ok());  // server-wide: any known token

  // `*` with all: delete anything.
  EXPECT_TRUE(admin->DeleteScene("run-1").ok());
  EXPECT_TRUE(admin->DeleteScene("other-1").ok());
}

TEST(AclTest, UnknownTokenUnauthenticated) {
  ServerOptions o = AclOptions();
  o.open_health = false;
  auto server = StartServer(o);
  ASSERT_TRUE(server);
  for (const std::string& token : std::vector<std::string>{"", "runneR", "runner2", "unner", vopt::server::Sha256Hex("runner")}) {
    auto c = Connect(*server, token);
    EXPECT_EQ(c->ListScenes().status().code(), StatusCode::kUnauthenticated) << token;
    EXPECT_EQ(c->CreateScene("run-9", SmallScene()).status().code(), StatusCode::kUnauthenticated) << token;
    EXPECT_EQ(CheckHealthRaw(*server, token).first.error_code(), grpc::StatusCode::UNAUTHENTICATED) << token;
  }
  // The hash in the file is not itself a token (asserted above); any ACL
  // token passes health behind the token.
  EXPECT_TRUE(CheckHealthRaw(*server, "viewer").first.ok());
}

TEST(AclTest, BadLinesRefusedWithTheLineNumber) {
  const std::string good = AclLine("t", "*", "all");
  const std::string hash = vopt::server::Sha256Hex("t");
  const std::vector<std::pair<std::string, std::string>> cases = {
      {good + "\n" + hash + " run-*\n", "test.acl:3: expected 3 fields"},
      {good + "plain-token-here run-* push\n", "test.acl:2: first field is not a SHA-256"},
      {hash.substr(1) + " run-* push\n", "test.acl:1: first field is not a SHA-256"},
      {hash.substr(0, 63) + "g run-* push\n", "test.acl:1: first field is not a SHA-256"},
      {"# c\n" + hash + " r*n push\n", "test.acl:2: scene pattern 'r*n' invalid"},
      {hash + " bad/name query\n", "test.acl:1: scene pattern 'bad/name' invalid"},
      {hash + " run-* push,write\n", "test.acl:1: action 'write' unknown"},
      {hash + " run-* push,\n", "test.acl:1: action '' unknown"},
      {"# only comments\n\n", "test.acl: no grants"},
  };
  for (const auto& [text, want] : cases) {
    auto acl = vopt::server::Acl::Parse(text, "test.acl");
    ASSERT_FALSE(acl.ok()) << text;
    EXPECT_EQ(acl.status().code(), StatusCode::kInvalidArgument);
    EXPECT_NE(acl.status().message().find(want), std::string::npos) << acl.status().message();
    EXPECT_EQ(acl.status().message().find("plain-token-here"), std::string::npos);  // never quoted
  }
  // The server refuses to start on one, and with a token file too.
  ServerOptions o = LoopbackOptions();
  o.acl_source = "test.acl";
  o.acl_text = good + hash + " run-* push,write\n";
  auto s = Server::Start(o);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.status().message().find("test.acl:2: action 'write' unknown"), std::string::npos) << s.status().ToString();
  o.acl_text = good;
  o.auth_token = "t";
  s = Server::Start(o);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.status().message().find("--acl and --auth-token-file"), std::string::npos) << s.status().ToString();
  // Upper-case hex is the same hash.
  std::string upper = hash;
  std::transform(upper.begin(), upper.end(), upper.begin(), [](unsigned char ch) { return std::toupper(ch); });
  auto acl = vopt::server::Acl::Parse(upper + " * query\n", "test.acl");
  ASSERT_TRUE(acl.ok()) << acl.status().ToString();
  ASSERT_NE((*acl)->Find("t"), nullptr);
  EXPECT_TRUE((*acl)->Find("t")->May("anything", vopt::server::kAclQuery));
  EXPECT_FALSE((*acl)->Find("t")->May("anything", vopt::server::kAclPush));
  EXPECT_EQ((*acl)->Find("u"), nullptr);
}

// A server, its client and scene "async", which never searches by itself.
struct AsyncScene {
  std::unique_ptr<vopt::server::Server> server = StartServer();
  std::unique_ptr<Client> c = Connect(*server);
  AsyncScene() {
    SceneSettings s = SmallScene();
    s.auto_search = vopt::core::AutoSearch::kNever;
    EXPECT_TRUE(c->CreateScene("async", s).ok());
  }
};

TEST(ServiceTest, AsyncPusherDropOldestAndBlock) {
  AsyncScene scene;
  Client* c = scene.c.get();
  const Volume v = TestVolume(20);
  {
    std::atomic<int> done{0};
    vopt::client::AsyncPusher pusher(c, "async", 1, vopt::client::AsyncPusher::Policy::kDropOldest,
                                     [&](const vopt::client::AsyncPusher::Result& r) {
                                       EXPECT_TRUE(r.status.ok()) << r.status.ToString();
                                       ++done;
                                     });
    for (int step = 0; step < 8; ++step) ASSERT_TRUE(pusher.Push(step, v.data.data(), DataType::kF32, DimsOf(v)).ok());
    pusher.Flush();
    const auto k = pusher.counters();
    EXPECT_EQ(k.queued, 8u);
    EXPECT_EQ(k.pushed + k.dropped, 8u);
    EXPECT_EQ(k.failed, 0u);
    EXPECT_EQ(done.load(), static_cast<int>(k.pushed));
  }
  EXPECT_EQ(c->GetScene("async")->current.step, 7);  // the newest always lands
  {
    vopt::client::AsyncPusher pusher(c, "async", 1, vopt::client::AsyncPusher::Policy::kBlock);
    for (int step = 10; step < 14; ++step) ASSERT_TRUE(pusher.Push(step, v.data.data(), DataType::kF32, DimsOf(v)).ok());
    pusher.Flush();
    EXPECT_EQ(pusher.counters().pushed, 4u);
    EXPECT_EQ(pusher.counters().dropped, 0u);
  }
  EXPECT_EQ(c->GetScene("async")->current.step, 13);
}

// A pusher refuses what PushTimestep refuses, with the same message, before
// it copies (null data used to be memcpy'd): nothing is queued, the scene
// keeps its timestep, and the pusher goes on taking good pushes.
TEST(ServiceTest, AsyncPusherRefusesBadInputAsPushTimestepDoes) {
  AsyncScene scene;
  Client* c = scene.c.get();
  const Volume v = TestVolume(20);
  vopt::client::AsyncPusher pusher(c, "async", 2, vopt::client::AsyncPusher::Policy::kBlock);
  ASSERT_TRUE(pusher.Push(1, v.data.data(), DataType::kF32, DimsOf(v)).ok());
  pusher.Flush();
  const vopt::client::Dims big{1 << 30, 1 << 30, 1 << 30};  // 2^92 bytes: does not fit 64 bits
  const struct {
    const void* data;
    vopt::client::Dims dims;
    vopt::client::Spacing spacing;
    vopt::client::Origin origin;
    const char* message;
  } cases[] = {
      {nullptr, DimsOf(v), {}, {}, "push data is null"},
      {v.data.data(), {20, -2, 20}, {}, {}, "dims 20x-2x20 invalid"},
      {v.data.data(), big, {}, {}, "dims 1073741824x1073741824x1073741824 invalid: the timestep's size does not fit 64 bits"},
      {v.data.data(), DimsOf(v), {1, -0.5, 1}, {}, "header.sy -0.5 invalid: spacing must be > 0 (0: default 1)"},
      {v.data.data(), DimsOf(v), {1, 1, INFINITY}, {}, "header.sz inf invalid: spacing must be > 0 (0: default 1)"},
      {v.data.data(), DimsOf(v), {}, {NAN, 0, 0}, "header.origin.x nan invalid: must be finite"},
  };
  for (const auto& k : cases) {
    const vopt::engine::Status queued = pusher.Push(2, k.data, DataType::kF32, k.dims, k.spacing, k.origin);
    EXPECT_EQ(queued.code(), StatusCode::kInvalidArgument) << queued.ToString();
    EXPECT_EQ(queued.message(), k.message);
    auto direct = c->PushTimestep("async", 2, k.data, DataType::kF32, k.dims, k.spacing, k.origin);
    ASSERT_FALSE(direct.ok());
    EXPECT_EQ(direct.status().message(), k.message);
  }
  EXPECT_EQ(pusher.counters().queued, 1u);
  EXPECT_EQ(c->GetScene("async")->current.step, 1);
  ASSERT_TRUE(pusher.Push(3, v.data.data(), DataType::kF32, DimsOf(v)).ok());
  pusher.Flush();
  EXPECT_EQ(pusher.counters().pushed, 2u);
  EXPECT_EQ(c->GetScene("async")->current.step, 3);
}

// A client of `server` over TLS trusting `certs`' ca; presenting
// `client_cert` (NAME.pem/NAME.key) unless empty.
std::unique_ptr<Client> ConnectTls(const Server& server, const TestCerts& certs, const std::string& client_cert,
                                   std::chrono::milliseconds deadline = 10s) {
  ClientOptions co;
  co.address = server.address();
  co.tls_root_cert_file = certs.Pem("ca");
  if (!client_cert.empty()) {
    co.tls_cert_file = certs.Pem(client_cert);
    co.tls_key_file = certs.Key(client_cert);
  }
  co.deadline = deadline;
  auto c = Client::Connect(co);
  EXPECT_TRUE(c.ok()) << c.status().ToString();
  return c.ok() ? std::move(c).value() : nullptr;
}

TEST(ServiceTest, Tls) {
  auto certs = MakeTestCerts();
  if (!certs) GTEST_SKIP() << "openssl not available";
  auto server = StartServer(TlsOptions(*certs));
  ASSERT_TRUE(server);
  auto secure = ConnectTls(*server, *certs, "");
  EXPECT_TRUE(secure->ListScenes().ok()) << secure->ListScenes().status().ToString();
  auto with_cert = ConnectTls(*server, *certs, "client");  // not asked for, not in the way
  EXPECT_TRUE(with_cert->ListScenes().ok()) << with_cert->ListScenes().status().ToString();
  ClientOptions co;
  co.address = server->address();
  co.deadline = 2s;
  auto plain = std::move(Client::Connect(co)).value();
  EXPECT_FALSE(plain->ListScenes().ok());  // plaintext against TLS
  server->Drain();
}

TEST(ServiceTest, MutualTls) {
  auto certs = MakeTestCerts();
  if (!certs) GTEST_SKIP() << "openssl not available";
  ServerOptions o = TlsOptions(*certs);
  o.tls_client_ca_pem = Slurp(certs->Pem("ca"));
  auto server = StartServer(o);
  ASSERT_TRUE(server);
  auto good = ConnectTls(*server, *certs, "client");
  auto listed = good->ListScenes();
  EXPECT_TRUE(listed.ok()) << listed.status().ToString();
  EXPECT_TRUE(good->CheckHealth().ok());
  // No certificate, and one from another CA: the handshake fails.
  auto none = ConnectTls(*server, *certs, "", 3s);
  EXPECT_EQ(none->ListScenes().status().code(), StatusCode::kUnavailable);
  EXPECT_FALSE(none->CheckHealth().ok());
  auto other = ConnectTls(*server, *certs, "other-client", 3s);
  EXPECT_EQ(other->ListScenes().status().code(), StatusCode::kUnavailable);
  // A self-signed server-side certificate presented as a client's.
  auto self = ConnectTls(*server, *certs, "other-ca", 3s);
  EXPECT_EQ(self->ListScenes().status().code(), StatusCode::kUnavailable);
  EXPECT_TRUE(good->ListScenes().ok());  // refusals leave the server serving
  server->Drain();
}

TEST(ServiceTest, MutualTlsNeedsTls) {
  ServerOptions o = LoopbackOptions();
  o.tls_client_ca_pem = "-----BEGIN CERTIFICATE-----\n";
  auto server = Server::Start(o);
  ASSERT_FALSE(server.ok());
  EXPECT_EQ(server.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(server.status().message().find("--tls-client-ca"), std::string::npos) << server.status().ToString();
}

TEST(ServiceTest, ClientCertificateOptionsChecked) {
  ClientOptions co;
  co.address = "127.0.0.1:1";
  co.tls_cert_file = "/nonexistent/client.pem";
  co.tls_key_file = "/nonexistent/client.key";
  auto no_tls = Client::Connect(co);  // a client certificate without TLS
  ASSERT_FALSE(no_tls.ok());
  EXPECT_NE(no_tls.status().message().find("--tls-ca"), std::string::npos) << no_tls.status().ToString();
  auto certs = MakeTestCerts();
  if (!certs) GTEST_SKIP() << "openssl not available";
  co.tls_root_cert_file = certs->Pem("ca");
  co.tls_key_file.clear();
  auto half = Client::Connect(co);
  ASSERT_FALSE(half.ok());
  EXPECT_NE(half.status().message().find("--tls-key"), std::string::npos) << half.status().ToString();
  co.tls_key_file = certs->Key("client");
  auto unreadable = Client::Connect(co);
  ASSERT_FALSE(unreadable.ok());
  EXPECT_NE(unreadable.status().message().find("/nonexistent/client.pem"), std::string::npos);
}

TEST(ServiceTest, UnixSocket) {
  ServerOptions o = LoopbackOptions();
  const std::string path = (std::filesystem::temp_directory_path() / ("vopt_test_" + std::to_string(::getpid()) + ".sock")).string();
  o.listen = "unix:" + path;
  auto server = StartServer(o);
  ASSERT_TRUE(server);
  EXPECT_EQ(server->address(), "unix:" + path);
  auto c = Connect(*server);
  EXPECT_TRUE(c->ListScenes().ok());
  server->Drain();
  std::filesystem::remove(path);
}

}  // namespace
