// The HTTPS server context: TLS 1.2 and 1.3 only, forward-secret AEAD ciphers, the server's
// certificate chain and key (PEM), and — for mutual TLS — the CA whose client certificates are
// required. See docs/deployment.md.
#pragma once

#include <boost/asio/ssl/context.hpp>
#include <filesystem>
#include <memory>
#include <stdexcept>
#include <string>

namespace cranio::server {

struct TlsFiles {
  std::filesystem::path cert_chain;  // PEM: the server certificate, then intermediates
  std::filesystem::path key;         // PEM private key (unencrypted: a service has no one to ask)
  std::filesystem::path client_ca;   // PEM CA bundle; empty: no client certificate asked
};

class TlsError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Throws TlsError naming the file and what OpenSSL said (unreadable, not PEM, key does not
// match the certificate, certificate expired or not yet valid).
std::shared_ptr<boost::asio::ssl::context> make_tls_context(const TlsFiles& files);

// What a certificate file says of itself, for logs and --check-config: subject and expiry.
std::string describe_certificate(const std::filesystem::path& cert_chain);

}  // namespace cranio::server
