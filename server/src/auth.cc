#include "auth.h"

namespace vopt::server {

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
  auto it = metadata.find("authorization");
  if (it == metadata.end()) {
    return engine::Status(engine::StatusCode::kUnauthenticated,
                          "missing 'authorization: Bearer <token>' metadata (the server was started with "
                          "--auth-token-file)");
  }
  std::string_view v(it->second.data(), it->second.size());
  constexpr std::string_view kBearer = "Bearer ";
  if (v.substr(0, kBearer.size()) != kBearer || !SameToken(v.substr(kBearer.size()), token)) {
    return engine::Status(engine::StatusCode::kUnauthenticated, "bearer token rejected");
  }
  return engine::Status::Ok();
}

}  // namespace vopt::server
