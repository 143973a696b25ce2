// CRC-32C (Castagnoli, reflected polynomial 0x82F63B78), the checksum of
// PushTimestep. SSE4.2 instruction when the CPU has it, else slicing-by-8.
#pragma once

#include <cstddef>
#include <cstdint>

namespace vopt {

// Extends a running CRC: Crc32c(Crc32c(0, a), b) == CRC-32C of a followed by b.
uint32_t Crc32cExtend(uint32_t crc, const void* data, size_t n);
inline uint32_t Crc32c(const void* data, size_t n) { return Crc32cExtend(0, data, n); }

}  // namespace vopt
