// CRC-32C (Castagnoli, reflected polynomial 0x82F63B78), the checksum of
// PushTimestep and of the files of --state-dir. On x86-64 CPUs with SSE4.2 (checked at run time) the crc32
// instruction over three interleaved streams; else slicing-by-8 tables.
#pragma once

#include <cstddef>
#include <cstdint>

namespace vopt {

// Extends a running CRC: Crc32c(Crc32c(0, a), b) == CRC-32C of a followed by b.
uint32_t Crc32cExtend(uint32_t crc, const void* data, size_t n);
inline uint32_t Crc32c(const void* data, size_t n) { return Crc32cExtend(0, data, n); }

// Copies n bytes from src to dst (which must not overlap) and extends crc
// over them in the same pass: the result equals Crc32cExtend(crc, src, n).
uint32_t Crc32cCopy(uint32_t crc, void* dst, const void* src, size_t n);

// The two implementations, for tests and benchmarks. Crc32cExtendHardware
// falls back to the tables where Crc32cHardwareAvailable() is false.
namespace crc32c_detail {
bool Crc32cHardwareAvailable();
uint32_t Crc32cExtendTable(uint32_t crc, const void* data, size_t n);
uint32_t Crc32cExtendHardware(uint32_t crc, const void* data, size_t n);
uint32_t Crc32cCopyTable(uint32_t crc, void* dst, const void* src, size_t n);
uint32_t Crc32cCopyHardware(uint32_t crc, void* dst, const void* src, size_t n);
}  // namespace crc32c_detail

}  // namespace vopt
