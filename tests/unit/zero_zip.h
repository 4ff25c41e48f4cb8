// A .zip holding one entry of `inflated_bytes` zeros, made in a second whatever its size: a
// deflate block of zeros compressed against a window of zeros is the same bytes every time,
// so one is repeated. `declared_bytes` (default: the truth) lets a test make an archive that
// lies about its size.
#pragma once

#include <zlib.h>

#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace cranio::testing {

inline std::string zero_zip(uint64_t inflated_bytes, std::optional<uint32_t> declared_bytes = {}) {
  constexpr uint64_t kChunk = 16u << 20;
  if (inflated_bytes % kChunk != 0 || inflated_bytes < 2 * kChunk || inflated_bytes > 0xffffffffu)
    throw std::invalid_argument("zero_zip: a multiple of 16 MiB, 32 MiB to 4 GiB");
  const std::vector<Bytef> zeros(kChunk, 0);
  z_stream z{};
  deflateInit2(&z, 9, Z_DEFLATED, -15, 9, Z_DEFAULT_STRATEGY);
  auto block = [&](int flush) {
    std::string out(kChunk / 100 + 4096, '\0');
    z.next_in = const_cast<Bytef*>(zeros.data());
    z.avail_in = flush == Z_FINISH ? 0 : static_cast<uInt>(kChunk);
    z.next_out = reinterpret_cast<Bytef*>(out.data());
    z.avail_out = static_cast<uInt>(out.size());
    deflate(&z, flush);
    out.erase(out.size() - z.avail_out);  // (resize: a g++ 12 -Wstringop-overflow false positive)
    return out;
  };
  const std::string first = block(Z_SYNC_FLUSH);
  const std::string repeated = block(Z_SYNC_FLUSH);
  const std::string last = block(Z_FINISH);
  deflateEnd(&z);
  std::string data = first;
  for (uint64_t i = 1; i < inflated_bytes / kChunk; ++i) data += repeated;
  data += last;
  uLong crc = crc32(0L, Z_NULL, 0);
  const uLong chunk_crc = crc32(crc32(0L, Z_NULL, 0), zeros.data(), static_cast<uInt>(kChunk));
  for (uint64_t i = 0; i < inflated_bytes / kChunk; ++i)
    crc = crc32_combine(crc, chunk_crc, static_cast<z_off_t>(kChunk));
  const uint32_t usize = declared_bytes.value_or(static_cast<uint32_t>(inflated_bytes));
  const std::string name = "zeros.dcm";
  std::string out;
  auto u16 = [&](uint32_t v) {
    out += static_cast<char>(v & 0xff);
    out += static_cast<char>((v >> 8) & 0xff);
  };
  auto u32 = [&](uint32_t v) {
    u16(v & 0xffff);
    u16(v >> 16);
  };
  auto common = [&] {
    u16(20), u16(0), u16(8), u16(0), u16(0x21);  // version, flags, deflate, time, date
    u32(static_cast<uint32_t>(crc)), u32(static_cast<uint32_t>(data.size())), u32(usize);
    u16(static_cast<uint32_t>(name.size()));
    u16(0);  // extra
  };
  u32(0x04034b50);
  common();
  out += name + data;
  const uint32_t cd_offset = static_cast<uint32_t>(out.size());
  u32(0x02014b50), u16(20);
  common();
  u16(0), u16(0), u16(0), u32(0), u32(0);  // comment, disk, attributes, local header at 0
  out += name;
  const uint32_t cd_size = static_cast<uint32_t>(out.size()) - cd_offset;
  u32(0x06054b50), u16(0), u16(0), u16(1), u16(1), u32(cd_size), u32(cd_offset), u16(0);
  return out;
}

}  // namespace cranio::testing
