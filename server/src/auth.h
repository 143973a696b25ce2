// Who may call. The bearer token: every call of a server started with a
// token carries `authorization: Bearer <token>`; ViewOptimiser, reflection
// and (with --no-open-health) health check it here. With --acl the accepted
// tokens are the ACL's, each with the scenes it may push to, query or
// delete (docs/service.md "Security"). Compared in constant time; a token
// is never logged or echoed.
#pragma once

#include <grpcpp/grpcpp.h>

#include <map>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "vopt/engine/status.h"

namespace vopt::server {

// given == token, in time that depends on token's length only (not on
// given's length or where they differ).
bool SameToken(std::string_view given, std::string_view token);

// OK when `token` is empty or the metadata carries it; else UNAUTHENTICATED
// (the message never quotes what the client sent).
engine::Status CheckBearer(const std::multimap<grpc::string_ref, grpc::string_ref>& metadata,
                           const std::string& token);

// Lower-case hex SHA-256 of `s` (64 characters).
std::string Sha256Hex(std::string_view s);

// What a token may do to a scene.
enum AclAction : unsigned { kAclPush = 1, kAclQuery = 2, kAclDelete = 4 };
const char* AclActionName(AclAction a);  // "push", "query", "delete"

// The --acl file: one grant a line, `SHA256-HEX-OF-TOKEN SCENE-PATTERN
// ACTIONS`, ACTIONS a comma list of push, query, delete or `all`, the
// pattern a scene name, `PREFIX*` or `*`; `#` starts a comment. One token
// may have several lines (its grants add up).
class Acl {
 public:
  struct Grant {
    std::string pattern;  // without the trailing '*' when prefix
    bool prefix = false;
    unsigned actions = 0;
    bool Matches(std::string_view scene) const;
  };
  struct Caller {
    std::string sha256;  // the token's, lower-case hex
    std::vector<Grant> grants;
    // Whether this caller may do `a` to `scene`.
    bool May(std::string_view scene, AclAction a) const;
  };

  // `source` (the file's name) heads every error: "SOURCE:LINE: what".
  static engine::StatusOr<std::shared_ptr<const Acl>> Parse(std::string_view text, const std::string& source);

  // The caller whose token this is, or nullptr; looks at every entry
  // whatever matches (constant time in the token).
  const Caller* Find(std::string_view token) const;
  size_t callers() const { return callers_.size(); }

 private:
  std::vector<Caller> callers_;
};

// How a service admits a call: the single token (empty: none needed), or
// with an ACL set, any of its tokens.
struct Gate {
  std::string token;
  std::shared_ptr<const Acl> acl;
  bool needed() const { return !token.empty() || acl != nullptr; }
  // OK when the metadata carries an accepted token; else UNAUTHENTICATED.
  // With an ACL, *caller (when given) is set to its entry.
  engine::Status Check(const std::multimap<grpc::string_ref, grpc::string_ref>& metadata,
                       const Acl::Caller** caller = nullptr) const;
};

// OK, or PERMISSION_DENIED naming the scene and the action (never the
// token). A null caller (no ACL) may do everything.
engine::Status Permit(const Acl::Caller* caller, std::string_view scene, AclAction a);

// Who a caller is, for its shares (docs/service.md "Memory", "Execution"):
// a push's staging (StagingAccount) and its explicit queries
// (core::QueryControl::client) are counted against it. The ACL caller (a
// prefix of its token's SHA-256) with an ACL (caller non-null), else the
// peer's host without the port (every unix-socket peer is one client).
std::string ClientOf(const grpc::CallbackServerContext& ctx, const Acl::Caller* caller);

}  // namespace vopt::server
