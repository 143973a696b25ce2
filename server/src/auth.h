// The bearer token: every call of a server started with a token carries
// `authorization: Bearer <token>`; ViewOptimiser, reflection and (with
// --no-open-health) health check it here. Compared in constant time; the
// token is never logged or echoed.
#pragma once

#include <grpcpp/grpcpp.h>

#include <map>
#include <string>
#include <string_view>

#include "vopt/engine/status.h"

namespace vopt::server {

// a == b, in time that depends on their lengths only.
bool SameToken(std::string_view a, std::string_view b);

// OK when `token` is empty or the metadata carries it; else UNAUTHENTICATED
// (the message never quotes what the client sent).
engine::Status CheckBearer(const std::multimap<grpc::string_ref, grpc::string_ref>& metadata,
                           const std::string& token);

}  // namespace vopt::server
