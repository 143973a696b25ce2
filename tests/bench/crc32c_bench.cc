// CRC-32C throughput (proto/src/crc32c.cc): the table path, the SSE4.2 path
// and, for the push's receive, memcpy, memcpy then CRC, and the one-pass
// Crc32cCopy. Median (and best) wall time of --runs runs over a --mib MiB
// buffer of random bytes; run by hand, figures go to docs/benchmarks.md.
//   crc32c_bench [--mib 64] [--runs 9]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <random>
#include <string>
#include <vector>

#include "vopt/engine/crc32c.h"

namespace {

using Clock = std::chrono::steady_clock;
namespace d = vopt::crc32c_detail;

volatile uint32_t g_sink;

#if defined(__x86_64__)
// The previous SSE4.2 loop: one stream, 8 bytes a step (latency-bound).
__attribute__((target("sse4.2"))) uint32_t OneStream(uint32_t crc, const uint8_t* p, size_t n) {
  uint64_t c = ~crc;
  for (; n >= 8; p += 8, n -= 8) {
    uint64_t v;
    std::memcpy(&v, p, 8);
    c = __builtin_ia32_crc32di(c, v);
  }
  uint32_t c32 = static_cast<uint32_t>(c);
  while (n--) c32 = __builtin_ia32_crc32qi(c32, *p++);
  return ~c32;
}
#endif

void Report(const char* name, size_t bytes, int runs, const std::function<uint32_t()>& fn) {
  g_sink = fn();  // warm-up: pages faulted in, tables built
  std::vector<double> ms;
  for (int r = 0; r < runs; ++r) {
    const auto t0 = Clock::now();
    g_sink = fn();
    ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
  }
  std::sort(ms.begin(), ms.end());
  const double med = ms[ms.size() / 2], best = ms.front();
  std::printf("| %-36s | %8.2f ms | %6.2f GB/s | %8.2f ms | %6.2f GB/s |\n", name, med, bytes / med / 1e6, best,
              bytes / best / 1e6);
}

}  // namespace

int main(int argc, char** argv) {
  size_t mib = 64;
  int runs = 9;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--mib") && i + 1 < argc) mib = std::strtoul(argv[++i], nullptr, 10);
    else if (!std::strcmp(argv[i], "--runs") && i + 1 < argc) runs = std::max(1, std::atoi(argv[++i]));
    else {
      std::fprintf(stderr, "usage: crc32c_bench [--mib N] [--runs N]\n");
      return 2;
    }
  }
  const size_t n = mib << 20;
  std::vector<uint8_t> src(n), dst(n);
  std::mt19937_64 rng(1);
  for (size_t i = 0; i + 8 <= n; i += 8) {
    const uint64_t v = rng();
    std::memcpy(&src[i], &v, 8);
  }
  std::memset(dst.data(), 0, n);
  std::printf("CRC-32C over %zu MiB, %d runs; SSE4.2 %s\n\n", mib, runs,
              d::Crc32cHardwareAvailable() ? "available" : "NOT available (the hardware rows are the tables)");
  std::printf("| %-36s | %11s | %11s | %11s | %11s |\n", "pass", "median", "", "best", "");
  std::printf("|%s|%s|%s|%s|%s|\n", std::string(38, '-').c_str(), std::string(13, '-').c_str(),
              std::string(13, '-').c_str(), std::string(13, '-').c_str(), std::string(13, '-').c_str());
  Report("CRC, tables (slicing-by-8)", n, runs, [&] { return d::Crc32cExtendTable(0, src.data(), n); });
#if defined(__x86_64__)
  if (d::Crc32cHardwareAvailable()) {
    Report("CRC, SSE4.2 one stream (before)", n, runs, [&] { return OneStream(0, src.data(), n); });
  }
#endif
  Report("CRC, SSE4.2 (3 streams)", n, runs, [&] { return d::Crc32cExtendHardware(0, src.data(), n); });
  Report("memcpy", n, runs, [&] {
    std::memcpy(dst.data(), src.data(), n);
    return uint32_t{dst[n / 2]};
  });
  // As the push receives it: 4 MiB chunks.
  constexpr size_t kChunk = 4u << 20;
  Report("memcpy then CRC, 4 MiB chunks", n, runs, [&] {
    uint32_t c = 0;
    for (size_t at = 0; at < n; at += kChunk) {
      const size_t k = std::min(kChunk, n - at);
      std::memcpy(dst.data() + at, src.data() + at, k);
      c = vopt::Crc32cExtend(c, src.data() + at, k);
    }
    return c;
  });
#if defined(__x86_64__)
  if (d::Crc32cHardwareAvailable()) {  // the server's Append before Crc32cCopy
    Report("memcpy then one-stream CRC (before)", n, runs, [&] {
      uint32_t c = 0;
      for (size_t at = 0; at < n; at += kChunk) {
        const size_t k = std::min(kChunk, n - at);
        std::memcpy(dst.data() + at, src.data() + at, k);
        c = OneStream(c, src.data() + at, k);
      }
      return c;
    });
  }
#endif
  Report("Crc32cCopy, 4 MiB chunks", n, runs, [&] {
    uint32_t c = 0;
    for (size_t at = 0; at < n; at += kChunk) {
      const size_t k = std::min(kChunk, n - at);
      c = vopt::Crc32cCopy(c, dst.data() + at, src.data() + at, k);
    }
    return c;
  });
  if (d::Crc32cExtendTable(0, src.data(), n) != d::Crc32cExtendHardware(0, src.data(), n)) {
    std::fprintf(stderr, "MISMATCH between the table and SSE4.2 paths\n");
    return 1;
  }
  return 0;
}
