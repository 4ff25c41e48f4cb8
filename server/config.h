// craniod's configuration: defaults, then a JSON config file, then command-line flags.
#pragma once

#include <cstdint>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <vector>

namespace cranio::server {

struct Config {
  std::string bind_address = "127.0.0.1";
  uint16_t port = 8080;  // 0 picks a free port (see ready_file)
  std::filesystem::path data_dir = "data";
  // The case store: empty = SQLite in data_dir/cranio.db; a postgresql:// URL = PostgreSQL,
  // shared by a fleet of craniods (blobs stay in data_dir/blobs: a shared mount for a fleet).
  std::string database;
  // This craniod's robot in the store: one live session per robot id, also across craniods
  // sharing a database. Empty: the one in data_dir/robot-id, written on first start with the
  // host's name (kept across renames of the host: faults and runs belong to it).
  std::string robot_id;
  // Content-addressed blobs (uploads, meshes, plans): empty = data_dir/blobs. A fleet sharing a
  // PostgreSQL store shares this folder too (a shared mount), or one craniod cannot read what
  // another stored.
  std::filesystem::path blob_dir;
  std::vector<std::filesystem::path> plugin_dirs;
  std::filesystem::path web_root;
  uint64_t max_body_bytes = 256ull << 20;  // CT volumes and meshes are large
  uint32_t max_header_bytes = 16u << 10;
  uint32_t max_json_body_bytes = 8u << 20;  // JSON requests are small; uploads are not JSON
  // Open connections (lowered to the file limit less a reserve), and the body bytes being
  // received by all of them together; see docs/security.md.
  int max_connections = 1000;
  uint64_t max_inflight_body_bytes = 1ull << 30;
  // Deadlines (see HttpDeadlines): a whole request header, a pause inside a body, and the
  // least average body rate once body_grace_ms has passed.
  int header_timeout_ms = 10000;
  int body_idle_timeout_ms = 15000;
  int body_grace_ms = 10000;
  uint64_t min_body_bytes_per_s = 16u << 10;
  // Uploaded models and clouds are parsed in a child craniod; it is killed after this long
  // (and may use 60 s of CPU and 4 GiB of address space). See docs/security.md.
  int import_timeout_s = 60;
  int threads = 2;  // I/O threads: sockets and the e-stop only, never a handler's work
  // Worker threads for request handlers (imports, planning, registration, …) and how many
  // requests may wait for one; beyond that a request is refused with 503 at once.
  int workers = 4;
  int max_queued_requests = 64;
  // The cell description: the robot's URDF (iiwa14.urdf). Empty: found next to the binary
  // (../share/cranio/cell) or in the build tree.
  std::filesystem::path cell_dir;
  std::string log_level = "info";
  // OpenIGTLink (navigation, 3D Slicer): the port it streams on, 0 = off; its address is
  // bind_address unless igtl_bind is set. See docs/slicer.md.
  uint16_t igtl_port = 18944;
  std::string igtl_bind;
  // HTTPS (and wss) on the same port: the certificate chain and key (PEM), and the CA that
  // client certificates must chain to for mutual TLS. See docs/deployment.md.
  std::filesystem::path tls_cert, tls_key, tls_client_ca;
  // Plain HTTP on an address other than loopback: refused unless this is set.
  bool insecure_http = false;
  // On start, when no model exists yet, add the built-in phantom skull (the demo uses it).
  bool seed_phantom = false;
  // After listening, the bound port is written here (tests and scripts use port 0).
  std::filesystem::path ready_file;
  // On first start the admin token is also written here (mode 0600).
  std::filesystem::path initial_token_file;
};

class ConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Result of parsing: either run with `config`, or print `message` and exit with `exit_code`.
struct ParsedArgs {
  Config config;
  bool exit_now = false;
  bool check_only = false;  // --check-config: check_config(config), print, exit
  int exit_code = 0;
  std::string message;
};

// Throws ConfigError naming the flag or config-file key that is wrong.
ParsedArgs parse_args(int argc, char** argv);

// An installed craniod's folders (install_layout.h) where the configuration names none: the
// plugins and the UI next to the binary. A build tree has neither, and nothing changes.
void apply_installed_defaults(Config& config);

// The host's name as a robot id (letters, digits, '.', '-'; others become '_').
std::string default_robot_id();
// 1 to 64 letters, digits, '.', '_' or '-'.
bool valid_robot_id(const std::string& id);

// Applies a JSON config file's keys onto `config`. Throws ConfigError.
void apply_config_file(const std::filesystem::path& file, Config& config);

}  // namespace cranio::server
