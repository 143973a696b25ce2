// CRC-32C: the SSE4.2 path (three interleaved streams) against the tables and
// a bitwise reference, at every small length and alignment, large odd
// sizes, streamed use and the copying variant.
#include "vopt/engine/crc32c.h"

#include <gtest/gtest.h>

#include <cstring>
#include <random>
#include <vector>

namespace {

using vopt::crc32c_detail::Crc32cCopyHardware;
using vopt::crc32c_detail::Crc32cCopyTable;
using vopt::crc32c_detail::Crc32cExtendHardware;
using vopt::crc32c_detail::Crc32cExtendTable;
using vopt::crc32c_detail::Crc32cHardwareAvailable;

// One bit at a time, straight from the definition.
uint32_t Bitwise(uint32_t crc, const uint8_t* p, size_t n) {
  crc = ~crc;
  while (n--) {
    crc ^= *p++;
    for (int k = 0; k < 8; ++k) crc = (crc & 1) ? (crc >> 1) ^ 0x82F63B78u : crc >> 1;
  }
  return ~crc;
}

std::vector<uint8_t> Random(size_t n, uint32_t seed) {
  std::mt19937 rng(seed);
  std::vector<uint8_t> v(n);
  for (auto& b : v) b = static_cast<uint8_t>(rng());
  return v;
}

TEST(Crc32cTest, HardwarePathIsUsedWhereAvailable) {
#if defined(__x86_64__)
  // Every x86-64 CPU this runs on since 2008 has SSE4.2; say so if not.
  if (!Crc32cHardwareAvailable()) GTEST_SKIP() << "no SSE4.2: only the table path is tested";
  SUCCEED();
#else
  EXPECT_FALSE(Crc32cHardwareAvailable());
#endif
}

TEST(Crc32cTest, CheckValueAndKnownVectors) {
  const char* s = "123456789";
  EXPECT_EQ(vopt::Crc32c(s, 9), 0xE3069283u);
  EXPECT_EQ(Crc32cExtendTable(0, s, 9), 0xE3069283u);
  EXPECT_EQ(Crc32cExtendHardware(0, s, 9), 0xE3069283u);
  // RFC 3720 (iSCSI) B.4.
  std::vector<uint8_t> v(32, 0);
  EXPECT_EQ(Crc32cExtendHardware(0, v.data(), 32), 0x8A9136AAu);
  EXPECT_EQ(Crc32cExtendTable(0, v.data(), 32), 0x8A9136AAu);
  std::fill(v.begin(), v.end(), 0xFF);
  EXPECT_EQ(Crc32cExtendHardware(0, v.data(), 32), 0x62A8AB43u);
  EXPECT_EQ(Crc32cExtendTable(0, v.data(), 32), 0x62A8AB43u);
  for (int i = 0; i < 32; ++i) v[i] = static_cast<uint8_t>(i);
  EXPECT_EQ(Crc32cExtendHardware(0, v.data(), 32), 0x46DD794Eu);
  EXPECT_EQ(Crc32cExtendTable(0, v.data(), 32), 0x46DD794Eu);
}

TEST(Crc32cTest, EmptyInputLeavesTheCrc) {
  EXPECT_EQ(vopt::Crc32c(nullptr, 0), 0u);
  EXPECT_EQ(Crc32cExtendTable(0, nullptr, 0), 0u);
  EXPECT_EQ(Crc32cExtendHardware(0, nullptr, 0), 0u);
  EXPECT_EQ(Crc32cExtendHardware(0xE3069283u, nullptr, 0), 0xE3069283u);
  EXPECT_EQ(Crc32cExtendTable(0xE3069283u, nullptr, 0), 0xE3069283u);
  EXPECT_EQ(vopt::Crc32cCopy(0x1234u, nullptr, nullptr, 0), 0x1234u);
}

TEST(Crc32cTest, EveryLengthTo300AtEveryAlignment) {
  const std::vector<uint8_t> buf = Random(300 + 16, 1);
  for (size_t start = 0; start < 16; ++start) {
    for (size_t n = 0; n + start <= buf.size() && n <= 300; ++n) {
      const uint8_t* p = buf.data() + start;
      const uint32_t ref = Bitwise(0, p, n);
      ASSERT_EQ(Crc32cExtendTable(0, p, n), ref) << "start " << start << " length " << n;
      ASSERT_EQ(Crc32cExtendHardware(0, p, n), ref) << "start " << start << " length " << n;
      ASSERT_EQ(Crc32cExtendHardware(0x9E3779B9u, p, n), Bitwise(0x9E3779B9u, p, n))
          << "start " << start << " length " << n;
    }
  }
}

TEST(Crc32cTest, LargeOddSizesMatchTheTables) {
  // Around the interleaved block sizes (3 x 8 KiB, 3 x 256 bytes) and past a
  // MiB, from odd starts.
  const size_t sizes[] = {767,    768,    769,     3 * 256 + 8, 24575,       24576,      24577,
                          24576 + 768 + 7, 49152 + 5, (1u << 20), (1u << 20) + 1, (1u << 20) + 7,
                          (1u << 20) + 12345, 3u << 20 | 0x3FF};
  const std::vector<uint8_t> buf = Random((3u << 20) + 4096, 2);
  for (size_t n : sizes) {
    for (size_t start : {0, 1, 3, 8, 13}) {
      const uint8_t* p = buf.data() + start;
      EXPECT_EQ(Crc32cExtendHardware(0, p, n), Crc32cExtendTable(0, p, n)) << "start " << start << " length " << n;
    }
  }
  EXPECT_EQ(Crc32cExtendHardware(0, buf.data() + 5, 1u << 20), Bitwise(0, buf.data() + 5, 1u << 20));
}

TEST(Crc32cTest, StreamedPiecesEqualTheWhole) {
  const std::vector<uint8_t> buf = Random((1u << 20) + 333, 3);
  const uint32_t whole = Crc32cExtendTable(0, buf.data(), buf.size());
  std::mt19937 rng(4);
  for (int trial = 0; trial < 20; ++trial) {
    uint32_t hw = 0, table = 0;
    size_t at = 0;
    while (at < buf.size()) {
      const size_t piece = std::min<size_t>(buf.size() - at, rng() % (trial < 10 ? 100000 : 700));
      hw = Crc32cExtendHardware(hw, buf.data() + at, piece);
      table = Crc32cExtendTable(table, buf.data() + at, piece);
      at += piece;
    }
    ASSERT_EQ(hw, whole) << "trial " << trial;
    ASSERT_EQ(table, whole) << "trial " << trial;
  }
}

TEST(Crc32cTest, CopyCopiesAndChecksums) {
  const std::vector<uint8_t> src = Random((1u << 20) + 4096, 5);
  std::mt19937 rng(6);
  for (int trial = 0; trial < 40; ++trial) {
    const size_t n = trial < 20 ? rng() % 400 : rng() % (1u << 20);
    const size_t so = rng() % 16, dof = rng() % 16;
    const uint32_t seed = trial % 2 ? 0u : 0xDEADBEEFu;
    const uint32_t want = Bitwise(seed, src.data() + so, n);
    for (bool hw : {false, true}) {
      std::vector<uint8_t> dst(n + 48, 0xA5);
      const uint32_t got = hw ? Crc32cCopyHardware(seed, dst.data() + 16 + dof, src.data() + so, n)
                              : Crc32cCopyTable(seed, dst.data() + 16 + dof, src.data() + so, n);
      ASSERT_EQ(got, want) << "hw " << hw << " length " << n;
      ASSERT_EQ(std::memcmp(dst.data() + 16 + dof, src.data() + so, n), 0) << "hw " << hw << " length " << n;
      for (size_t i = 0; i < 16 + dof; ++i) ASSERT_EQ(dst[i], 0xA5) << "written before the range";
      for (size_t i = 16 + dof + n; i < dst.size(); ++i) ASSERT_EQ(dst[i], 0xA5) << "written past the range";
    }
  }
}

}  // namespace
