#include "http/tls_context.h"

#include <openssl/err.h>
#include <openssl/pem.h>
#include <openssl/ssl.h>
#include <openssl/x509.h>
#include <openssl/x509err.h>

#include <cstdio>
#include <fstream>

namespace cranio::server {
namespace {

namespace ssl = boost::asio::ssl;

// TLS 1.2's suites with forward secrecy and AEAD only; TLS 1.3's defaults are all of that.
constexpr const char* kTls12Ciphers =
    "ECDHE-ECDSA-AES128-GCM-SHA256:ECDHE-RSA-AES128-GCM-SHA256:ECDHE-ECDSA-AES256-GCM-SHA384:"
    "ECDHE-RSA-AES256-GCM-SHA384:ECDHE-ECDSA-CHACHA20-POLY1305:ECDHE-RSA-CHACHA20-POLY1305";

std::string openssl_errors() {
  std::string out;
  while (const unsigned long e = ERR_get_error()) {
    char text[256];
    ERR_error_string_n(e, text, sizeof text);
    if (!out.empty()) out += "; ";
    out += text;
  }
  return out.empty() ? "no detail" : out;
}

void readable(const std::filesystem::path& file, const std::string& what) {
  std::ifstream in(file);
  if (!in) throw TlsError(what + " '" + file.string() + "' cannot be read");
}

struct X509Free {
  void operator()(X509* x) const { X509_free(x); }
};
using X509Ptr = std::unique_ptr<X509, X509Free>;

X509Ptr read_first_certificate(const std::filesystem::path& file) {
  FILE* f = std::fopen(file.c_str(), "r");
  if (!f) throw TlsError("certificate '" + file.string() + "' cannot be read");
  X509Ptr cert(PEM_read_X509(f, nullptr, nullptr, nullptr));
  std::fclose(f);
  if (!cert)
    throw TlsError("certificate '" + file.string() + "' is not a PEM certificate (" +
                   openssl_errors() + ")");
  return cert;
}

std::string asn1_time(const ASN1_TIME* t) {
  struct tm tm {};
  if (!ASN1_TIME_to_tm(t, &tm)) return "?";
  char text[32];
  std::strftime(text, sizeof text, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return text;
}

}  // namespace

std::string describe_certificate(const std::filesystem::path& cert_chain) {
  const X509Ptr cert = read_first_certificate(cert_chain);
  char subject[512];
  X509_NAME_oneline(X509_get_subject_name(cert.get()), subject, sizeof subject);
  return std::string(subject) + ", valid " + asn1_time(X509_get0_notBefore(cert.get())) + " to " +
         asn1_time(X509_get0_notAfter(cert.get()));
}

std::shared_ptr<ssl::context> make_tls_context(const TlsFiles& files) {
  readable(files.cert_chain, "certificate");
  readable(files.key, "private key");
  // A certificate out of its validity would fail every client's handshake, each one with a
  // message only the client sees: refuse to start instead.
  const X509Ptr cert = read_first_certificate(files.cert_chain);
  if (X509_cmp_current_time(X509_get0_notAfter(cert.get())) < 0)
    throw TlsError("certificate '" + files.cert_chain.string() + "' expired on " +
                   asn1_time(X509_get0_notAfter(cert.get())));
  if (X509_cmp_current_time(X509_get0_notBefore(cert.get())) > 0)
    throw TlsError("certificate '" + files.cert_chain.string() + "' is not valid before " +
                   asn1_time(X509_get0_notBefore(cert.get())));

  auto ctx = std::make_shared<ssl::context>(ssl::context::tls_server);
  SSL_CTX* native = ctx->native_handle();
  SSL_CTX_set_min_proto_version(native, TLS1_2_VERSION);
  ctx->set_options(ssl::context::default_workarounds | ssl::context::no_compression |
                   ssl::context::single_dh_use);
  SSL_CTX_set_options(native, SSL_OP_CIPHER_SERVER_PREFERENCE | SSL_OP_NO_RENEGOTIATION);
  if (SSL_CTX_set_cipher_list(native, kTls12Ciphers) != 1)
    throw TlsError("the TLS 1.2 cipher list was refused (" + openssl_errors() + ")");
  ERR_clear_error();
  if (SSL_CTX_use_certificate_chain_file(native, files.cert_chain.c_str()) != 1)
    throw TlsError("certificate '" + files.cert_chain.string() + "': " + openssl_errors());
  if (SSL_CTX_use_PrivateKey_file(native, files.key.c_str(), SSL_FILETYPE_PEM) != 1) {
    const bool mismatch = ERR_GET_REASON(ERR_peek_last_error()) == X509_R_KEY_VALUES_MISMATCH;
    const std::string detail = openssl_errors();
    if (mismatch)
      throw TlsError("private key '" + files.key.string() + "' does not match certificate '" +
                     files.cert_chain.string() + "'");
    throw TlsError("private key '" + files.key.string() + "': " + detail);
  }
  if (SSL_CTX_check_private_key(native) != 1)
    throw TlsError("private key '" + files.key.string() + "' does not match certificate '" +
                   files.cert_chain.string() + "'");
  if (!files.client_ca.empty()) {
    readable(files.client_ca, "client CA");
    if (SSL_CTX_load_verify_locations(native, files.client_ca.c_str(), nullptr) != 1)
      throw TlsError("client CA '" + files.client_ca.string() + "': " + openssl_errors());
    // The CA's names in the CertificateRequest, so a browser offers the right certificate.
    if (STACK_OF(X509_NAME)* names = SSL_load_client_CA_file(files.client_ca.c_str()))
      SSL_CTX_set_client_CA_list(native, names);
    ctx->set_verify_mode(ssl::verify_peer | ssl::verify_fail_if_no_peer_cert);
    // With client certificates OpenSSL refuses to resume a session (a browser's next
    // connection, an e-stop after idle) unless the sessions carry this server's context id.
    static const unsigned char kContext[] = "craniod";
    SSL_CTX_set_session_id_context(native, kContext, sizeof kContext - 1);
  }
  return ctx;
}

}  // namespace cranio::server
