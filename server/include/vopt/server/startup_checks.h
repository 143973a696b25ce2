// What vopt-server checks before it builds its listener (docs/interface.md
// "vopt-server", docs/service.md "Security"): the PEM files of its TLS
// flags, and that an address beyond loopback is not served without a token
// or mutual TLS unless --insecure-open says so.
#pragma once

#include <string>

#include "vopt/engine/status.h"

namespace vopt::server {

struct ServerOptions;

// What a PEM file must hold: a certificate (--tls-cert, --tls-client-ca)
// or a private key (--tls-key).
enum class PemKind { kCertificate, kPrivateKey };

// Reads `path` (the value of `flag`) into *contents and checks it: readable,
// not empty, at least one "-----BEGIN X-----" ... "-----END X-----" block of
// the kind wanted (X CERTIFICATE; or a PRIVATE KEY: PRIVATE KEY, RSA PRIVATE
// KEY, EC PRIVATE KEY), each such block's body base64 that decodes to DER.
// INVALID_ARGUMENT naming the flag, the path and what is wrong (the line,
// for a bad body).
engine::Status ReadPemFile(const std::string& flag, const std::string& path, PemKind kind, std::string* contents);
// The same checks on PEM text already read (`source` names it in errors).
engine::Status CheckPem(const std::string& source, const std::string& text, PemKind kind);

// Whether `listen` ("HOST:PORT", "[V6]:PORT" or "unix:PATH") is reachable
// only from this machine: a unix socket, localhost, 127.0.0.0/8 or ::1.
bool IsLoopbackListen(const std::string& listen);

// FAILED_PRECONDITION when options.listen is beyond loopback with neither a
// token (auth_token, acl_text) nor mutual TLS (tls_client_ca_pem) and not
// options.insecure_open; the message says why and names --insecure-open.
engine::Status CheckOpenListen(const ServerOptions& options);

}  // namespace vopt::server
