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

// given == token, in time that depends on token's length only (not on
// given's length or where they differ).
bool SameToken(std::string_view given, std::string_view token);

// OK when `token` is empty or the metadata carries it; else UNAUTHENTICATED
// (the message never quotes what the client sent).
engine::Status CheckBearer(const std::multimap<grpc::string_ref, grpc::string_ref>& metadata,
                           const std::string& token);

}  // namespace vopt::server
