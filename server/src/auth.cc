#include "auth.h"

#include <openssl/evp.h>

#include <cctype>

#include "vopt/engine/number_text.h"
#include "vopt/wire/convert.h"

namespace vopt::server {

namespace {

using engine::Status;

// The token after "Bearer ", or UNAUTHENTICATED (missing or another scheme).
engine::StatusOr<std::string_view> BearerOf(const std::multimap<grpc::string_ref, grpc::string_ref>& metadata,
                                            const char* configured_by) {
  auto it = metadata.find("authorization");
  if (it == metadata.end()) {
    return Status(engine::StatusCode::kUnauthenticated,
                  std::string("missing 'authorization: Bearer <token>' metadata (the server was started with ") +
                      configured_by + ")");
  }
  std::string_view v(it->second.data(), it->second.size());
  constexpr std::string_view kBearer = "Bearer ";
  if (v.substr(0, kBearer.size()) != kBearer) {
    return Status(engine::StatusCode::kUnauthenticated, "bearer token rejected");
  }
  return v.substr(kBearer.size());
}

Status Rejected() { return Status(engine::StatusCode::kUnauthenticated, "bearer token rejected"); }

}  // namespace

bool SameToken(std::string_view given, std::string_view token) {
  // Every byte of the token is looked at whatever `given` holds: the time
  // tells neither where they differ nor how long `given` is.
  unsigned char d = given.size() == token.size() ? 0 : 1;
  for (size_t i = 0; i < token.size(); ++i) {
    const unsigned char g = i < given.size() ? static_cast<unsigned char>(given[i]) : 0;
    d |= static_cast<unsigned char>(g ^ static_cast<unsigned char>(token[i]));
  }
  return d == 0;
}

engine::Status CheckBearer(const std::multimap<grpc::string_ref, grpc::string_ref>& metadata,
                           const std::string& token) {
  if (token.empty()) return engine::Status::Ok();
  auto given = BearerOf(metadata, "--auth-token-file");
  if (!given.ok()) return given.status();
  if (!SameToken(*given, token)) return Rejected();
  return engine::Status::Ok();
}

std::string Sha256Hex(std::string_view s) {
  unsigned char md[EVP_MAX_MD_SIZE];
  unsigned int n = 0;
  EVP_Digest(s.data(), s.size(), md, &n, EVP_sha256(), nullptr);
  static constexpr char kHex[] = "0123456789abcdef";
  std::string out;
  out.reserve(2 * n);
  for (unsigned int i = 0; i < n; ++i) {
    out.push_back(kHex[md[i] >> 4]);
    out.push_back(kHex[md[i] & 15]);
  }
  return out;
}

const char* AclActionName(AclAction a) {
  switch (a) {
    case kAclPush: return "push";
    case kAclQuery: return "query";
    case kAclDelete: return "delete";
  }
  return "?";
}

bool Acl::Grant::Matches(std::string_view scene) const {
  return prefix ? scene.substr(0, pattern.size()) == pattern : scene == pattern;
}

bool Acl::Caller::May(std::string_view scene, AclAction a) const {
  for (const Grant& g : grants) {
    if ((g.actions & a) && g.Matches(scene)) return true;
  }
  return false;
}

engine::StatusOr<std::shared_ptr<const Acl>> Acl::Parse(std::string_view text, const std::string& source) {
  auto acl = std::make_shared<Acl>();
  size_t line_no = 0;
  while (!text.empty()) {
    ++line_no;
    const size_t eol = text.find('\n');
    std::string_view line = text.substr(0, eol);
    text = eol == std::string_view::npos ? std::string_view() : text.substr(eol + 1);
    if (const size_t hash = line.find('#'); hash != std::string_view::npos) line = line.substr(0, hash);
    std::vector<std::string_view> fields;
    size_t i = 0;
    while (i < line.size()) {
      while (i < line.size() && std::isspace(static_cast<unsigned char>(line[i]))) ++i;
      const size_t start = i;
      while (i < line.size() && !std::isspace(static_cast<unsigned char>(line[i]))) ++i;
      if (i > start) fields.push_back(line.substr(start, i - start));
    }
    if (fields.empty()) continue;
    const std::string where = source + ":" + std::to_string(line_no) + ": ";
    auto bad = [&](const std::string& what) { return engine::InvalidArgument(where + what); };
    if (fields.size() != 3) {
      return bad("expected 3 fields (SHA256-OF-TOKEN SCENE-PATTERN ACTIONS), got " + std::to_string(fields.size()));
    }
    // The token's hash: 64 hex digits. Never quoted back (it may be a
    // token pasted by mistake).
    std::string sha;
    for (char ch : fields[0]) {
      if (!std::isxdigit(static_cast<unsigned char>(ch))) break;
      sha.push_back(static_cast<char>(std::tolower(static_cast<unsigned char>(ch))));
    }
    if (sha.size() != 64 || fields[0].size() != 64) {
      return bad("first field is not a SHA-256 (64 hex digits) of a token: put the hash, not the token "
                 "(printf %s \"$TOKEN\" | sha256sum)");
    }
    Grant g;
    std::string pattern(fields[1]);
    if (!pattern.empty() && pattern.back() == '*') {
      g.prefix = true;
      pattern.pop_back();
    }
    if (pattern.find('*') != std::string::npos) {
      return bad("scene pattern '" + engine::Printable(fields[1]) + "' invalid: '*' only at the end (PREFIX* or *)");
    }
    if (!pattern.empty() || !g.prefix) {
      if (Status s = wire::CheckSceneName(pattern, "scene pattern"); !s.ok()) return bad(s.message());
    }
    g.pattern = std::move(pattern);
    std::string_view actions = fields[2];
    while (true) {
      const size_t comma = actions.find(',');
      const std::string_view a = actions.substr(0, comma);
      if (a == "push") g.actions |= kAclPush;
      else if (a == "query") g.actions |= kAclQuery;
      else if (a == "delete") g.actions |= kAclDelete;
      else if (a == "all") g.actions |= kAclPush | kAclQuery | kAclDelete;
      else return bad("action '" + engine::Printable(a) + "' unknown: expected push, query, delete or all (comma list)");
      if (comma == std::string_view::npos) break;
      actions = actions.substr(comma + 1);
    }
    Caller* caller = nullptr;
    for (Caller& c : acl->callers_) {
      if (c.sha256 == sha) caller = &c;
    }
    if (!caller) {
      acl->callers_.emplace_back();
      caller = &acl->callers_.back();
      caller->sha256 = sha;
    }
    caller->grants.push_back(std::move(g));
  }
  if (acl->callers_.empty()) return engine::InvalidArgument(source + ": no grants (every token would be refused)");
  return std::shared_ptr<const Acl>(std::move(acl));
}

const Acl::Caller* Acl::Find(std::string_view token) const {
  const std::string sha = Sha256Hex(token);
  const Caller* found = nullptr;
  for (const Caller& c : callers_) {
    if (SameToken(sha, c.sha256)) found = &c;
  }
  return found;
}

engine::Status Gate::Check(const std::multimap<grpc::string_ref, grpc::string_ref>& metadata,
                           const Acl::Caller** caller) const {
  if (caller) *caller = nullptr;
  if (!acl) return CheckBearer(metadata, token);
  auto given = BearerOf(metadata, "--acl");
  if (!given.ok()) return given.status();
  const Acl::Caller* c = acl->Find(*given);
  if (!c) return Rejected();
  if (caller) *caller = c;
  return engine::Status::Ok();
}

engine::Status Permit(const Acl::Caller* caller, std::string_view scene, AclAction a) {
  if (!caller || caller->May(scene, a)) return engine::Status::Ok();
  return engine::Status(engine::StatusCode::kPermissionDenied, std::string("this token may not ") + AclActionName(a) +
                                                                   " scene '" + engine::Printable(scene) + "' (--acl)");
}

std::string ClientOf(const grpc::CallbackServerContext& ctx, const Acl::Caller* caller) {
  if (caller != nullptr) return "token sha256:" + caller->sha256.substr(0, 16);
  std::string peer = ctx.peer();  // "ipv4:1.2.3.4:PORT", "ipv6:[::1]:PORT", "unix:PATH"
  if (peer.rfind("ipv4:", 0) == 0 || peer.rfind("ipv6:", 0) == 0) {
    const auto colon = peer.rfind(':');
    if (colon != std::string::npos && colon > 5) peer.resize(colon);
  } else if (peer.rfind("unix:", 0) == 0) {
    peer = "unix:";
  }
  return peer;
}

}  // namespace vopt::server
