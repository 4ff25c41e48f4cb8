// Content hashing, secure random tokens and base64 (OpenSSL).
#pragma once

#include <string>
#include <string_view>

namespace cranio {

// Lower-case hex SHA-256 of `bytes`.
std::string sha256_hex(std::string_view bytes);

// Incremental SHA-256 for streams too large to hold at once.
class Sha256 {
 public:
  Sha256();
  ~Sha256();
  Sha256(const Sha256&) = delete;
  Sha256& operator=(const Sha256&) = delete;
  void update(std::string_view bytes);
  std::string finish_hex();  // call once

 private:
  void* ctx_;  // EVP_MD_CTX*, kept opaque so callers need no OpenSSL headers
};

// `byte_count` bytes from the OS CSPRNG, hex-encoded. Throws std::runtime_error on failure.
std::string random_hex(size_t byte_count);

// Standard base64 (RFC 4648, padded) of `bytes`.
std::string base64(std::string_view bytes);

}  // namespace cranio
