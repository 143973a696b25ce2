#include "vopt/server/startup_checks.h"

#include <cerrno>
#include <cstring>
#include <fstream>
#include <sstream>
#include <vector>

#include "vopt/engine/number_text.h"
#include "vopt/server/server.h"

namespace vopt::server {

using engine::Status;

namespace {

constexpr const char kBegin[] = "-----BEGIN ";
constexpr const char kEnd[] = "-----END ";
constexpr const char kDashes[] = "-----";

struct PemBlock {
  std::string label;  // "CERTIFICATE", "PRIVATE KEY", ...
  int line = 0;       // of its BEGIN line, from 1
  std::vector<std::pair<int, std::string>> body;  // (line, text)
  bool ended = false;
};

std::vector<std::string> Lines(const std::string& text) {
  std::vector<std::string> out;
  std::string line;
  std::istringstream in(text);
  while (std::getline(in, line)) {
    while (!line.empty() && (line.back() == '\r' || line.back() == ' ' || line.back() == '\t')) line.pop_back();
    out.push_back(line);
  }
  return out;
}

// "LABEL" of "-----BEGIN LABEL-----" (prefix kBegin or kEnd); empty if not such a line.
std::string LabelOf(const std::string& line, const char* prefix) {
  const size_t p = std::strlen(prefix), d = std::strlen(kDashes);
  if (line.size() <= p + d || line.compare(0, p, prefix) != 0 || line.compare(line.size() - d, d, kDashes) != 0) {
    return "";
  }
  return line.substr(p, line.size() - p - d);
}

bool Wanted(const std::string& label, PemKind kind) {
  if (kind == PemKind::kCertificate) return label == "CERTIFICATE";
  return label == "PRIVATE KEY" || label == "RSA PRIVATE KEY" || label == "EC PRIVATE KEY";
}

int Base64Value(char c) {
  if (c >= 'A' && c <= 'Z') return c - 'A';
  if (c >= 'a' && c <= 'z') return c - 'a' + 26;
  if (c >= '0' && c <= '9') return c - '0' + 52;
  if (c == '+') return 62;
  if (c == '/') return 63;
  return -1;
}

// Empty when the block's body is base64 that decodes to DER (a SEQUENCE);
// else what is wrong with it.
std::string BodyProblem(const PemBlock& b) {
  std::string all;
  for (const auto& [line, text] : b.body) {
    if (text.find(':') != std::string::npos) {
      return "line " + std::to_string(line) + ": a header line ('" + engine::Printable(text, 40) +
             "'): an encrypted key, which vopt-server cannot use (decrypt it: openssl pkey -in KEY -out PLAIN)";
    }
    for (char c : text) {
      if (Base64Value(c) < 0 && c != '=') {
        return "line " + std::to_string(line) + ": '" + engine::Printable(std::string(1, c)) +
               "' is not base64 (the body of a PEM block is base64)";
      }
    }
    all += text;
  }
  if (all.empty()) return "the block is empty";
  const size_t pad = all.find('=');
  if (all.size() % 4 != 0 || (pad != std::string::npos && (all.size() - pad > 2 ||
                                                           all.find_first_not_of('=', pad) != std::string::npos))) {
    return "its base64 body is truncated or badly padded (" + std::to_string(all.size()) + " characters)";
  }
  const int first = (Base64Value(all[0]) << 2) | (all.size() > 1 ? Base64Value(all[1]) >> 4 : 0);
  if (first != 0x30) return "its body does not decode to DER (the first byte is not a SEQUENCE)";
  return "";
}

// The blocks of `text`, or what is wrong with their framing.
std::string ParseBlocks(const std::vector<std::string>& lines, std::vector<PemBlock>* blocks) {
  PemBlock* open = nullptr;
  for (size_t i = 0; i < lines.size(); ++i) {
    const std::string& l = lines[i];
    const int n = static_cast<int>(i) + 1;
    if (const std::string begin = LabelOf(l, kBegin); !begin.empty()) {
      if (open) return "line " + std::to_string(n) + ": BEGIN " + begin + " inside the " + open->label + " block of line " +
                       std::to_string(open->line) + " (no END " + open->label + " line before it)";
      blocks->push_back({begin, n, {}, false});
      open = &blocks->back();
    } else if (const std::string end = LabelOf(l, kEnd); !end.empty()) {
      if (!open) return "line " + std::to_string(n) + ": END " + end + " without its BEGIN line";
      if (end != open->label) {
        return "line " + std::to_string(n) + ": END " + end + " closes the BEGIN " + open->label + " of line " +
               std::to_string(open->line);
      }
      open->ended = true;
      open = nullptr;
    } else if (open && !l.empty()) {
      open->body.emplace_back(n, l);
    }
  }
  if (open) return "the " + open->label + " block of line " + std::to_string(open->line) + " has no END line (truncated?)";
  return "";
}

}  // namespace

Status CheckPem(const std::string& source, const std::string& text, PemKind kind) {
  const char* want = kind == PemKind::kCertificate ? "a CERTIFICATE" : "a PRIVATE KEY";
  auto bad = [&](const std::string& what) { return engine::InvalidArgument(source + " invalid: " + what); };
  if (text.empty()) return bad("the file is empty (expected " + std::string(want) + " in PEM)");
  std::vector<PemBlock> blocks;
  if (std::string p = ParseBlocks(Lines(text), &blocks); !p.empty()) return bad(p);
  std::string others;
  int wanted = 0;
  for (const PemBlock& b : blocks) {
    if (!Wanted(b.label, kind)) {
      others += (others.empty() ? "" : ", ") + b.label;
      continue;
    }
    ++wanted;
    if (std::string p = BodyProblem(b); !p.empty()) {
      return bad("the " + b.label + " block of line " + std::to_string(b.line) + ": " + p);
    }
  }
  if (wanted == 0) {
    if (blocks.empty()) {
      return bad("no '-----BEGIN ...-----' line: not PEM (expected " + std::string(want) + " block; " +
                 std::to_string(text.size()) + " bytes)");
    }
    return bad("no " + std::string(want).substr(std::string(want).find(' ') + 1) + " block (it holds " + others +
               "; expected " + want + ")");
  }
  return Status::Ok();
}

Status ReadPemFile(const std::string& flag, const std::string& path, PemKind kind, std::string* contents) {
  const std::string source = flag + " '" + engine::Printable(path, 200) + "'";
  std::ifstream in(path, std::ios::binary);
  if (!in) return engine::InvalidArgument(source + " invalid: cannot read it (" + std::strerror(errno) + ")");
  std::ostringstream s;
  s << in.rdbuf();
  *contents = s.str();
  return CheckPem(source, *contents, kind);
}

bool IsLoopbackListen(const std::string& listen) {
  if (listen.rfind("unix:", 0) == 0 || listen.rfind("unix-abstract:", 0) == 0) return true;
  std::string host;
  if (!listen.empty() && listen[0] == '[') {
    const size_t close = listen.find(']');
    if (close == std::string::npos) return false;
    host = listen.substr(1, close - 1);
  } else {
    const size_t colon = listen.rfind(':');
    host = colon == std::string::npos ? listen : listen.substr(0, colon);
  }
  if (host == "localhost" || host == "::1") return true;
  // 127.0.0.0/8: "127." and then digits and dots.
  if (host.rfind("127.", 0) != 0) return false;
  int dots = 0;
  for (char c : host) {
    if (c == '.') ++dots;
    else if (c < '0' || c > '9') return false;
  }
  return dots == 3;
}

Status CheckOpenListen(const ServerOptions& o) {
  if (o.insecure_open || IsLoopbackListen(o.listen)) return Status::Ok();
  if (!o.auth_token.empty() || !o.acl_text.empty() || !o.tls_client_ca_pem.empty()) return Status::Ok();
  return engine::FailedPrecondition(
      "--listen '" + engine::Printable(o.listen) +
      "' is reachable beyond this machine, and neither a token (--auth-token-file, --acl) nor mutual TLS "
      "(--tls-client-ca) is set: any client could push, delete and query every scene. Give one of them, listen on "
      "loopback (127.0.0.1:PORT), or pass --insecure-open to serve it open anyway");
}

}  // namespace vopt::server
