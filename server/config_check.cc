#include "config_check.h"

#include <unistd.h>

#include <boost/asio/ip/address.hpp>
#include <fstream>
#include <system_error>

#include "http/tls_context.h"
#include "storage/database.h"

namespace cranio::server {
namespace {

namespace fs = std::filesystem;

bool writable(const fs::path& dir) {
  return ::access(dir.c_str(), W_OK | X_OK) == 0;
}

// The data folder may not exist yet (craniod creates it): then its nearest existing parent
// must be writable.
void check_data_dir(const fs::path& dir, ConfigCheck& out) {
  std::error_code ec;
  if (fs::exists(dir, ec)) {
    if (!fs::is_directory(dir, ec))
      out.problems.push_back("data_dir " + dir.string() + " is not a folder");
    else if (!writable(dir))
      out.problems.push_back("data_dir " + dir.string() + " is not writable by this user");
    else
      out.notes.push_back("data_dir " + dir.string() +
                          (fs::exists(dir / "cranio.db", ec) ? " (has a database)" : " (empty)"));
    return;
  }
  fs::path parent = fs::absolute(dir, ec).parent_path();
  while (!parent.empty() && !fs::exists(parent, ec)) parent = parent.parent_path();
  if (parent.empty() || !fs::is_directory(parent, ec))
    out.problems.push_back("data_dir " + dir.string() + " does not exist and cannot be created (" +
                           (parent.empty() ? std::string("no parent") : parent.string()) +
                           " is not a folder)");
  else if (!writable(parent))
    out.problems.push_back("data_dir " + dir.string() + " does not exist and cannot be created (" +
                           parent.string() + " is not writable)");
  else
    out.notes.push_back("data_dir " + dir.string() + " (will be created)");
}

void check_address(const std::string& setting, const std::string& address, ConfigCheck& out) {
  boost::system::error_code ec;
  boost::asio::ip::make_address(address, ec);
  if (ec) out.problems.push_back(setting + " '" + address + "' is not an IP address");
}

}  // namespace

ConfigCheck check_config(const Config& c) {
  ConfigCheck out;
  check_data_dir(c.data_dir, out);
  check_address("bind", c.bind_address, out);
  if (!c.igtl_bind.empty()) check_address("igtl_bind", c.igtl_bind, out);
  if (c.igtl_port != 0 && c.igtl_port == c.port)
    out.problems.push_back("igtl_port " + std::to_string(c.igtl_port) + " is also the HTTP port");
  std::error_code ec;
  if (c.plugin_dirs.empty()) out.problems.push_back("plugin_dirs: none given, no robot can run");
  for (const auto& d : c.plugin_dirs) {
    if (!fs::is_directory(d, ec)) {
      out.problems.push_back("plugin_dir " + d.string() + " is not a folder");
      continue;
    }
    int so = 0;
    for (const auto& e : fs::directory_iterator(d, ec)) so += e.path().extension() == ".so";
    if (so == 0)
      out.problems.push_back("plugin_dir " + d.string() + " holds no .so file");
    else
      out.notes.push_back("plugin_dir " + d.string() + ": " + std::to_string(so) + " plugin files");
  }
  if (!c.web_root.empty() && !fs::exists(c.web_root / "index.html", ec))
    out.problems.push_back("web_root " + c.web_root.string() + " has no index.html");
  if (!c.cell_dir.empty() && !fs::exists(c.cell_dir / "iiwa14.urdf", ec))
    out.problems.push_back("cell_dir " + c.cell_dir.string() + " has no iiwa14.urdf");
  if (storage::is_postgres_url(c.database)) {
    try {
      storage::open_postgres(c.database);  // connects, changes nothing
      out.notes.push_back("database " + storage::redact_url(c.database) +
                          " (PostgreSQL, reachable)");
    } catch (const storage::StorageError& e) {
      out.problems.push_back(std::string("database: ") + e.what());
    }
  } else {
    out.notes.push_back("database " +
                        (c.database.empty() ? (c.data_dir / "cranio.db").string() : c.database) +
                        " (SQLite)");
  }
  {
    std::ifstream stored(c.data_dir / "robot-id");
    std::string id;
    if (!c.robot_id.empty())
      out.notes.push_back("robot_id " + c.robot_id);
    else if (stored && std::getline(stored, id))
      out.notes.push_back("robot_id " + id + " (from " + (c.data_dir / "robot-id").string() + ")");
    else
      out.notes.push_back("robot_id " + default_robot_id() + " (the host's name, written to " +
                          (c.data_dir / "robot-id").string() + " on first start)");
  }
  if (!c.tls_cert.empty()) {
    try {
      make_tls_context({c.tls_cert, c.tls_key, c.tls_client_ca});
      out.notes.push_back("tls: " + describe_certificate(c.tls_cert) +
                          (c.tls_client_ca.empty() ? std::string()
                                                   : "; client certificates from " +
                                                         c.tls_client_ca.string() + " required"));
    } catch (const TlsError& e) {
      out.problems.push_back(std::string("tls: ") + e.what());
    }
  } else {
    out.notes.push_back("plain HTTP on " + c.bind_address +
                        (c.insecure_http ? " (--insecure-http)" : " (loopback only)"));
  }
  return out;
}

}  // namespace cranio::server
