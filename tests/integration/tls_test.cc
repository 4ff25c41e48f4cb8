// HTTPS and wss on craniod's one port, with certificates made here by the openssl CLI: a test
// CA, a server certificate for 127.0.0.1 it signed, a client certificate it signed (mutual
// TLS) and one it did not. Checks what a hospital's IT would: TLS 1.2+ only, no suite without
// forward secrecy, plain HTTP answered with a clear refusal, client certificates enforced, and
// a server that refuses to start on bad TLS files or on the network without TLS.
#include <openssl/evp.h>
#include <openssl/pem.h>
#include <openssl/ssl.h>
#include <openssl/x509.h>
#include <sys/wait.h>
#include <unistd.h>

#include <boost/asio/connect.hpp>
#include <boost/asio/ssl.hpp>
#include <boost/beast/ssl.hpp>
#include <boost/beast/websocket/ssl.hpp>
#include <cstdlib>
#include <fstream>

#include "craniod_process.h"
#include "http_client.h"
#include "server_fixture.h"

namespace cranio::testing {
namespace {

namespace fs = std::filesystem;
namespace net = boost::asio;
namespace ssl = net::ssl;
namespace beast = boost::beast;
namespace websocket = beast::websocket;
using tcp = net::ip::tcp;

void sh(const std::string& command) {
  ASSERT_EQ(std::system(("set -e; " + command + " 2>/dev/null").c_str()), 0) << command;
}

// The test PKI in `dir`: ca.pem, server.{pem,key}, client.{pem,key} (signed by the CA),
// stranger.{pem,key} (self-signed), other.key (a key that matches no certificate).
void make_pki(const fs::path& dir) {
  const std::string d = dir.string();
  const std::string ec = "-newkey ec -pkeyopt ec_paramgen_curve:P-256 -nodes";
  sh("cd " + d + " && openssl req -x509 " + ec +
     " -keyout ca.key -out ca.pem -days 2 -subj '/CN=Cranio Test CA'");
  std::ofstream(dir / "server.ext") << "subjectAltName=IP:127.0.0.1\nextendedKeyUsage=serverAuth\n";
  std::ofstream(dir / "client.ext") << "extendedKeyUsage=clientAuth\n";
  for (const std::string who : {"server", "client"})
    sh("cd " + d + " && openssl req " + ec + " -keyout " + who + ".key -out " + who +
       ".csr -subj '/CN=" + who + "' && openssl x509 -req -in " + who +
       ".csr -CA ca.pem -CAkey ca.key -CAcreateserial -days 2 -out " + who + ".pem -extfile " +
       who + ".ext");
  sh("cd " + d + " && openssl req -x509 " + ec +
     " -keyout stranger.key -out stranger.pem -days 2 -subj '/CN=stranger'");
  sh("cd " + d +
     " && openssl genpkey -algorithm EC -pkeyopt ec_paramgen_curve:P-256 -out other.key");
}

struct ClientOptions {
  int max_version = 0;  // 0: the library's newest
  std::string tls12_ciphers;
  fs::path cert, key;  // a client certificate
};

ClientOptions offering(int max_version, std::string tls12_ciphers = {}) {
  ClientOptions o;
  o.max_version = max_version;
  o.tls12_ciphers = std::move(tls12_ciphers);
  return o;
}

ClientOptions presenting(fs::path cert, fs::path key) {
  ClientOptions o;
  o.cert = std::move(cert);
  o.key = std::move(key);
  return o;
}

ssl::context client_context(const fs::path& pki, const ClientOptions& o) {
  ssl::context ctx(ssl::context::tls_client);
  ctx.load_verify_file((pki / "ca.pem").string());
  ctx.set_verify_mode(ssl::verify_peer);
  // The client offers what the server must refuse: old versions and weak suites need the
  // library's own floor lowered, or the refusal would be the client's.
  SSL_CTX_set_security_level(ctx.native_handle(), 0);
  SSL_CTX_set_min_proto_version(ctx.native_handle(), TLS1_VERSION);
  if (o.max_version) SSL_CTX_set_max_proto_version(ctx.native_handle(), o.max_version);
  if (!o.tls12_ciphers.empty())
    SSL_CTX_set_cipher_list(ctx.native_handle(), o.tls12_ciphers.c_str());
  if (!o.cert.empty()) {
    ctx.use_certificate_chain_file(o.cert.string());
    ctx.use_private_key_file(o.key.string(), ssl::context::pem);
  }
  return ctx;
}

struct HttpsResult {
  bool connected = false;  // handshake and exchange completed
  std::string error;
  int status = 0;
  std::string body;
  std::string protocol, cipher;
};

HttpsResult https_get(uint16_t port, const fs::path& pki, const std::string& target,
                      const ClientOptions& o = {}) {
  HttpsResult out;
  net::io_context ioc;
  ssl::context ctx = client_context(pki, o);
  beast::ssl_stream<beast::tcp_stream> stream(ioc, ctx);
  stream.set_verify_callback(ssl::host_name_verification("127.0.0.1"));
  beast::error_code ec;
  beast::get_lowest_layer(stream).connect(tcp::endpoint(net::ip::make_address("127.0.0.1"), port),
                                          ec);
  if (ec) return out.error = "connect: " + ec.message(), out;
  stream.handshake(ssl::stream_base::client, ec);
  if (ec) return out.error = "handshake: " + ec.message(), out;
  out.protocol = SSL_get_version(stream.native_handle());
  out.cipher = SSL_get_cipher_name(stream.native_handle());
  http::request<http::empty_body> req(http::verb::get, target, 11);
  req.set(http::field::host, "127.0.0.1");
  http::write(stream, req, ec);
  if (ec) return out.error = "write: " + ec.message(), out;
  beast::flat_buffer buffer;
  http::response<http::string_body> res;
  http::read(stream, buffer, res, ec);  // a refused client certificate (TLS 1.3) shows here
  if (ec) return out.error = "read: " + ec.message(), out;
  out.connected = true;
  out.status = res.result_int();
  out.body = res.body();
  return out;
}

// Debian's /etc/ssl/openssl.cnf already sets TLS 1.2 as the least version: started under it
// the server would refuse TLS 1.0 even without its own floor. Started with an empty OpenSSL
// configuration, the refusals below are craniod's.
std::unique_ptr<Craniod> start_without_system_tls_policy(const fs::path& dir,
                                                         const std::vector<std::string>& args) {
  const fs::path empty = dir / "openssl-empty.cnf";
  std::ofstream(empty) << "# no system policy\n";
  ::setenv("OPENSSL_CONF", empty.c_str(), 1);
  auto server = std::make_unique<Craniod>(dir / "data", args);
  ::unsetenv("OPENSSL_CONF");
  return server;
}

class Tls : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = std::make_unique<TempDir>();
    pki_ = dir_->path() / "pki";
    fs::create_directories(pki_);
    make_pki(pki_);
    auto args = standard_args(dir_->path() / "web");
    args.insert(args.end(), {"--tls-cert", (pki_ / "server.pem").string(), "--tls-key",
                             (pki_ / "server.key").string()});
    server_ = start_without_system_tls_policy(dir_->path(), args);
  }
  static void TearDownTestSuite() {
    server_.reset();
    dir_.reset();
  }
  static uint16_t port() { return server_->port(); }

  static inline std::unique_ptr<TempDir> dir_;
  static inline fs::path pki_;
  static inline std::unique_ptr<Craniod> server_;
};

TEST_F(Tls, AnswersHttpsWithTheCertificateTheClientVerifies) {
  const HttpsResult r = https_get(port(), pki_, "/api/v1/health");
  ASSERT_TRUE(r.connected) << r.error;
  EXPECT_EQ(r.status, 200) << r.body;
  EXPECT_EQ(r.protocol, "TLSv1.3");
}

TEST_F(Tls, RefusesTlsOlderThan12) {
  for (const int version : {TLS1_VERSION, TLS1_1_VERSION}) {
    const HttpsResult r = https_get(port(), pki_, "/api/v1/health", offering(version));
    EXPECT_FALSE(r.connected) << "TLS version 0x" << std::hex << version << ": " << r.protocol;
    EXPECT_NE(r.error.find("handshake"), std::string::npos) << r.error;
  }
}

TEST_F(Tls, Tls12ServesForwardSecretAeadSuitesOnly) {
  const HttpsResult good = https_get(port(), pki_, "/api/v1/health",
                                     offering(TLS1_2_VERSION, "ECDHE-ECDSA-AES128-GCM-SHA256"));
  ASSERT_TRUE(good.connected) << good.error;
  EXPECT_EQ(good.protocol, "TLSv1.2");
  EXPECT_EQ(good.status, 200);
  // CBC (with SHA-1, and with SHA-256), forward secret but not AEAD: offered alone, each
  // must be refused. (Static-key suites cannot even be agreed with this ECDSA certificate.)
  for (const std::string weak : {"ECDHE-ECDSA-AES128-SHA", "ECDHE-ECDSA-AES128-SHA256"}) {
    const HttpsResult r = https_get(port(), pki_, "/api/v1/health", offering(TLS1_2_VERSION, weak));
    EXPECT_FALSE(r.connected) << weak << " was accepted";
  }
}

TEST_F(Tls, PlainHttpOnTheHttpsPortIsToldToUseHttps) {
  const std::string reply =
      raw_exchange(port(), "GET /api/v1/health HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n");
  EXPECT_EQ(reply.rfind("HTTP/1.1 400", 0), 0u) << reply;
  EXPECT_NE(reply.find("\"https_required\""), std::string::npos) << reply;
  // and the server is still there for the next client
  EXPECT_TRUE(https_get(port(), pki_, "/api/v1/health").connected);
}

TEST_F(Tls, WebSocketRunsOverTls) {
  net::io_context ioc;
  ssl::context ctx = client_context(pki_, {});
  websocket::stream<beast::ssl_stream<tcp::socket>> ws(ioc, ctx);
  beast::get_lowest_layer(ws).connect(tcp::endpoint(net::ip::make_address("127.0.0.1"), port()));
  ws.next_layer().set_verify_callback(ssl::host_name_verification("127.0.0.1"));
  ws.next_layer().handshake(ssl::stream_base::client);
  ws.handshake("127.0.0.1", "/api/v1/events?access_token=" + server_->admin_token());
  beast::flat_buffer buffer;
  ws.read(buffer);
  const json hello = json::parse(beast::buffers_to_string(buffer.data()));
  EXPECT_EQ(hello["type"], "hello");
  ws.close(websocket::close_code::normal);
}

TEST(TlsMutual, RequiresAClientCertificateFromTheConfiguredCa) {
  TempDir dir;
  const fs::path pki = dir.path() / "pki";
  fs::create_directories(pki);
  make_pki(pki);
  auto args = standard_args(dir.path() / "web");
  args.insert(args.end(),
              {"--tls-cert", (pki / "server.pem").string(), "--tls-key",
               (pki / "server.key").string(), "--tls-client-ca", (pki / "ca.pem").string()});
  auto server_owner = start_without_system_tls_policy(dir.path(), args);
  Craniod& server = *server_owner;
  const HttpsResult none = https_get(server.port(), pki, "/api/v1/health");
  EXPECT_FALSE(none.connected) << "no client certificate, yet " << none.status;
  const HttpsResult stranger = https_get(server.port(), pki, "/api/v1/health",
                                         presenting(pki / "stranger.pem", pki / "stranger.key"));
  EXPECT_FALSE(stranger.connected) << "a certificate the CA did not sign, yet " << stranger.status;
  const HttpsResult member = https_get(server.port(), pki, "/api/v1/health",
                                       presenting(pki / "client.pem", pki / "client.key"));
  ASSERT_TRUE(member.connected) << member.error;
  EXPECT_EQ(member.status, 200);
  // A browser's next connection resumes the session: with client certificates that needs the
  // server's session context. openssl s_client (a real client that keeps the TLS 1.3 ticket
  // it is sent after the handshake) connects twice, the second time with the first's session.
  const std::string client =
      "openssl s_client -connect 127.0.0.1:" + std::to_string(server.port()) + " -CAfile " +
      (pki / "ca.pem").string() + " -cert " + (pki / "client.pem").string() + " -key " +
      (pki / "client.key").string() + " -ign_eof";
  const std::string get =
      "printf 'GET /api/v1/health HTTP/1.1\\r\\nHost: 127.0.0.1\\r\\n"
      "Connection: close\\r\\n\\r\\n' | timeout 10 ";
  const fs::path sess = dir.path() / "session.pem", out1 = dir.path() / "s1",
                 out2 = dir.path() / "s2";
  std::system(
      (get + client + " -sess_out " + sess.string() + " >" + out1.string() + " 2>&1").c_str());
  std::system(
      (get + client + " -sess_in " + sess.string() + " >" + out2.string() + " 2>&1").c_str());
  auto slurp_text = [](const fs::path& f) {
    std::ifstream in(f);
    return std::string((std::istreambuf_iterator<char>(in)), {});
  };
  const std::string first = slurp_text(out1), again = slurp_text(out2);
  EXPECT_NE(first.find("HTTP/1.1 200"), std::string::npos) << first;
  EXPECT_NE(again.find("Reused, TLSv1.3"), std::string::npos) << again;
  EXPECT_NE(again.find("HTTP/1.1 200"), std::string::npos) << again;
}

// craniod started with `args` exits at once with `code` and says `expected` on stderr.
void expect_refused_start(const std::vector<std::string>& args, int code,
                          const std::string& expected) {
  std::string command = CRANIOD_PATH;
  for (const auto& a : args) command += " '" + a + "'";
  const fs::path err = fs::temp_directory_path() / ("craniod-tls-" + std::to_string(::getpid()));
  const int status = std::system((command + " >/dev/null 2>" + err.string()).c_str());
  std::ifstream in(err);
  const std::string text((std::istreambuf_iterator<char>(in)), {});
  fs::remove(err);
  EXPECT_TRUE(WIFEXITED(status)) << text;
  EXPECT_EQ(WEXITSTATUS(status), code) << text;
  EXPECT_NE(text.find(expected), std::string::npos) << "stderr: " << text;
}

TEST(TlsStart, RefusesBadTlsFilesNamingThem) {
  TempDir dir;
  const fs::path pki = dir.path() / "pki";
  fs::create_directories(pki);
  make_pki(pki);
  const std::string data = (dir.path() / "data").string();
  const std::string cert = (pki / "server.pem").string(), key = (pki / "server.key").string();
  const std::vector<std::string> base = {"--data-dir", data, "--port", "0", "--igtl-port", "0"};
  auto with = [&](std::vector<std::string> extra) {
    auto a = base;
    a.insert(a.end(), extra.begin(), extra.end());
    return a;
  };
  expect_refused_start(with({"--tls-cert", cert}), 2, "--tls-cert needs --tls-key");
  expect_refused_start(with({"--tls-cert", cert, "--tls-key", (pki / "other.key").string()}), 1,
                       "does not match certificate");
  expect_refused_start(with({"--tls-cert", (pki / "missing.pem").string(), "--tls-key", key}), 1,
                       "missing.pem' cannot be read");
  expect_refused_start(with({"--tls-cert", key, "--tls-key", key}), 1, "is not a PEM certificate");
  // On the network without TLS: refused unless asked for by name.
  expect_refused_start(with({"--bind", "0.0.0.0"}), 2, "--insecure-http");
}

// A self-signed certificate that was valid from two days ago until yesterday (the openssl CLI
// of Debian 12 cannot date one in the past, so it is made with the library).
void write_expired_certificate(const fs::path& cert, const fs::path& key) {
  EVP_PKEY* pkey = EVP_EC_gen("P-256");
  ASSERT_NE(pkey, nullptr);
  X509* x = X509_new();
  X509_set_version(x, 2);
  ASN1_INTEGER_set(X509_get_serialNumber(x), 1);
  X509_gmtime_adj(X509_getm_notBefore(x), -2 * 86400);
  X509_gmtime_adj(X509_getm_notAfter(x), -86400);
  X509_set_pubkey(x, pkey);
  X509_NAME* name = X509_get_subject_name(x);
  X509_NAME_add_entry_by_txt(name, "CN", MBSTRING_ASC,
                             reinterpret_cast<const unsigned char*>("expired"), -1, -1, 0);
  X509_set_issuer_name(x, name);
  ASSERT_GT(X509_sign(x, pkey, EVP_sha256()), 0);
  FILE* c = std::fopen(cert.c_str(), "w");
  PEM_write_X509(c, x);
  std::fclose(c);
  FILE* k = std::fopen(key.c_str(), "w");
  PEM_write_PrivateKey(k, pkey, nullptr, nullptr, 0, nullptr, nullptr);
  std::fclose(k);
  X509_free(x);
  EVP_PKEY_free(pkey);
}

TEST(TlsStart, AnExpiredCertificateIsRefusedAtStart) {
  TempDir dir;
  const fs::path cert = dir.path() / "old.pem", key = dir.path() / "old.key";
  write_expired_certificate(cert, key);
  expect_refused_start({"--data-dir", (dir.path() / "data").string(), "--port", "0", "--igtl-port",
                        "0", "--tls-cert", cert.string(), "--tls-key", key.string()},
                       1, "old.pem' expired on ");
}

TEST(TlsStart, InsecureHttpOnTheNetworkStartsWhenAskedFor) {
  TempDir dir;
  auto args = standard_args(dir.path() / "web");
  args.insert(args.end(), {"--bind", "0.0.0.0", "--insecure-http"});
  Craniod server(dir.path() / "data", args);
  EXPECT_EQ(request(server.port(), http::verb::get, "/api/v1/health").status, 200);
}

}  // namespace
}  // namespace cranio::testing
