#include "auth.h"

namespace vopt::server {

bool SameToken(std::string_view a, std::string_view b) {
  if (a.size() != b.size()) return false;
  unsigned char d = 0;
  for (size_t i = 0; i < a.size(); ++i) d |= static_cast<unsigned char>(a[i] ^ b[i]);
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
