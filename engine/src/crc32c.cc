#include "vopt/engine/crc32c.h"

#include <cstring>

#if defined(__x86_64__)
#include <nmmintrin.h>
#endif

namespace vopt {
namespace {

constexpr uint32_t kPoly = 0x82F63B78u;

struct Tables {
  uint32_t t[8][256];
  Tables() {
    for (uint32_t i = 0; i < 256; ++i) {
      uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = (c & 1) ? (c >> 1) ^ kPoly : c >> 1;
      t[0][i] = c;
    }
    for (uint32_t i = 0; i < 256; ++i) {
      for (int s = 1; s < 8; ++s) t[s][i] = (t[s - 1][i] >> 8) ^ t[0][t[s - 1][i] & 0xFF];
    }
  }
};

const Tables& GetTables() {
  static const Tables tables;
  return tables;
}

// The CRC register without the pre- and post-inversion throughout.
uint32_t Software(uint32_t crc, const uint8_t* p, size_t n) {
  const Tables& T = GetTables();
  while (n >= 8) {
    uint32_t lo, hi;
    std::memcpy(&lo, p, 4);
    std::memcpy(&hi, p + 4, 4);
    lo ^= crc;
    crc = T.t[7][lo & 0xFF] ^ T.t[6][(lo >> 8) & 0xFF] ^ T.t[5][(lo >> 16) & 0xFF] ^
          T.t[4][lo >> 24] ^ T.t[3][hi & 0xFF] ^ T.t[2][(hi >> 8) & 0xFF] ^
          T.t[1][(hi >> 16) & 0xFF] ^ T.t[0][hi >> 24];
    p += 8;
    n -= 8;
  }
  while (n--) crc = (crc >> 8) ^ T.t[0][(crc ^ *p++) & 0xFF];
  return crc;
}

#if defined(__x86_64__)
// Three streams of kLong (then kShort) bytes each are checksummed at once, so
// the crc32 instruction's latency (3 cycles, one issued a cycle) is hidden;
// the three registers are then combined: the register is linear in its start
// value, so CRC(a b c) = (CRC(a) * x^(8L) + CRC(b)) * x^(8L) + CRC(c) mod P,
// with CRC(b) and CRC(c) started from 0.
constexpr size_t kLong = 8192;
constexpr size_t kShort = 256;

// a * b modulo P, both reflected (bit 31 is x^0).
uint32_t MultModP(uint32_t a, uint32_t b) {
  uint32_t p = 0;
  for (uint32_t m = 1u << 31; m != 0; m >>= 1) {
    if (a & m) p ^= b;
    b = (b & 1) ? (b >> 1) ^ kPoly : b >> 1;
  }
  return p;
}

// x^(8n) mod P: the register x^0 advanced over n zero bytes.
uint32_t XPow8n(size_t n) {
  const Tables& T = GetTables();
  uint32_t c = 1u << 31;
  while (n--) c = (c >> 8) ^ T.t[0][c & 0xFF];
  return c;
}

// Multiplication by a fixed x^(8L) is linear over GF(2): a table per byte
// of the register.
struct Shift {
  uint32_t t[4][256];
  explicit Shift(size_t len) {
    const uint32_t x = XPow8n(len);
    for (int k = 0; k < 4; ++k) {
      for (uint32_t b = 0; b < 256; ++b) t[k][b] = MultModP(x, b << (8 * k));
    }
  }
  uint32_t operator()(uint32_t c) const {
    return t[0][c & 0xFF] ^ t[1][(c >> 8) & 0xFF] ^ t[2][(c >> 16) & 0xFF] ^ t[3][c >> 24];
  }
};

struct Shifts {
  Shift long_{kLong};
  Shift short_{kShort};
};

const Shifts& GetShifts() {
  static const Shifts shifts;
  return shifts;
}

inline uint64_t Load8(const uint8_t* p) {
  uint64_t v;
  std::memcpy(&v, p, 8);
  return v;
}
inline void Store8(uint8_t* d, uint64_t v) { std::memcpy(d, &v, 8); }

// kCopy: also stores every byte read to d.
template <bool kCopy, size_t kLen>
__attribute__((target("sse4.2"), always_inline)) inline uint32_t Blocks3(uint32_t crc, const Shift& shift,
                                                                         const uint8_t*& p, uint8_t*& d,
                                                                         size_t& n) {
  while (n >= 3 * kLen) {
    uint64_t c0 = crc, c1 = 0, c2 = 0;
    for (size_t i = 0; i < kLen; i += 8) {
      const uint64_t v0 = Load8(p + i), v1 = Load8(p + kLen + i), v2 = Load8(p + 2 * kLen + i);
      c0 = _mm_crc32_u64(c0, v0);
      c1 = _mm_crc32_u64(c1, v1);
      c2 = _mm_crc32_u64(c2, v2);
      if (kCopy) {
        Store8(d + i, v0);
        Store8(d + kLen + i, v1);
        Store8(d + 2 * kLen + i, v2);
      }
    }
    crc = shift(static_cast<uint32_t>(c0)) ^ static_cast<uint32_t>(c1);
    crc = shift(crc) ^ static_cast<uint32_t>(c2);
    p += 3 * kLen;
    if (kCopy) d += 3 * kLen;
    n -= 3 * kLen;
  }
  return crc;
}

template <bool kCopy>
__attribute__((target("sse4.2"))) uint32_t Hardware(uint32_t crc, const uint8_t* p, uint8_t* d, size_t n) {
  // Byte steps up to an 8-byte aligned source.
  while (n > 0 && (reinterpret_cast<uintptr_t>(p) & 7) != 0) {
    if (kCopy) *d++ = *p;
    crc = _mm_crc32_u8(crc, *p++);
    --n;
  }
  const Shifts& s = GetShifts();
  crc = Blocks3<kCopy, kLong>(crc, s.long_, p, d, n);
  crc = Blocks3<kCopy, kShort>(crc, s.short_, p, d, n);
  uint64_t c = crc;
  while (n >= 8) {
    const uint64_t v = Load8(p);
    c = _mm_crc32_u64(c, v);
    if (kCopy) {
      Store8(d, v);
      d += 8;
    }
    p += 8;
    n -= 8;
  }
  crc = static_cast<uint32_t>(c);
  while (n--) {
    if (kCopy) *d++ = *p;
    crc = _mm_crc32_u8(crc, *p++);
  }
  return crc;
}

bool HaveHardware() {
  static const bool have = [] {
    __builtin_cpu_init();
    return __builtin_cpu_supports("sse4.2") != 0;
  }();
  return have;
}
#else
bool HaveHardware() { return false; }
#endif

}  // namespace

namespace crc32c_detail {

bool Crc32cHardwareAvailable() { return HaveHardware(); }

uint32_t Crc32cExtendTable(uint32_t crc, const void* data, size_t n) {
  return ~Software(~crc, static_cast<const uint8_t*>(data), n);
}

uint32_t Crc32cCopyTable(uint32_t crc, void* dst, const void* src, size_t n) {
  if (n > 0) std::memcpy(dst, src, n);
  return Crc32cExtendTable(crc, src, n);
}

uint32_t Crc32cExtendHardware(uint32_t crc, const void* data, size_t n) {
#if defined(__x86_64__)
  if (HaveHardware()) return ~Hardware<false>(~crc, static_cast<const uint8_t*>(data), nullptr, n);
#endif
  return Crc32cExtendTable(crc, data, n);
}

uint32_t Crc32cCopyHardware(uint32_t crc, void* dst, const void* src, size_t n) {
#if defined(__x86_64__)
  if (HaveHardware()) {
    return ~Hardware<true>(~crc, static_cast<const uint8_t*>(src), static_cast<uint8_t*>(dst), n);
  }
#endif
  return Crc32cCopyTable(crc, dst, src, n);
}

}  // namespace crc32c_detail

uint32_t Crc32cExtend(uint32_t crc, const void* data, size_t n) {
  return crc32c_detail::Crc32cExtendHardware(crc, data, n);
}

uint32_t Crc32cCopy(uint32_t crc, void* dst, const void* src, size_t n) {
  return crc32c_detail::Crc32cCopyHardware(crc, dst, src, n);
}

}  // namespace vopt
