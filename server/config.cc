#include "config.h"

#include <unistd.h>

#include <boost/asio/ip/address.hpp>
#include <boost/program_options.hpp>
#include <cctype>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "cranio/version.h"
#include "install_layout.h"
#include "storage/database.h"

namespace cranio::server {
namespace {

namespace po = boost::program_options;
using nlohmann::json;

template <typename T>
T get_number(const json& j, const std::string& key, const std::filesystem::path& file, T lo, T hi) {
  if (!j.is_number_integer())
    throw ConfigError(file.string() + ": '" + key + "' must be an integer");
  const auto v = j.get<int64_t>();
  if (v < static_cast<int64_t>(lo) || v > static_cast<int64_t>(hi))
    throw ConfigError(file.string() + ": '" + key + "' = " + std::to_string(v) + " is outside [" +
                      std::to_string(lo) + ", " + std::to_string(hi) + "]");
  return static_cast<T>(v);
}

std::string get_string(const json& j, const std::string& key, const std::filesystem::path& file) {
  if (!j.is_string()) throw ConfigError(file.string() + ": '" + key + "' must be a string");
  return j.get<std::string>();
}

}  // namespace

bool valid_robot_id(const std::string& id) {
  return !id.empty() && id.size() <= 64 &&
         id.find_first_not_of(
             "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789._-") ==
             std::string::npos;
}

std::string default_robot_id() {
  char name[256] = {};
  if (::gethostname(name, sizeof name - 1) != 0 || !name[0]) return "robot-1";
  std::string s(name);
  for (char& ch : s)
    if (!std::isalnum(static_cast<unsigned char>(ch)) && ch != '.' && ch != '-') ch = '_';
  return s.substr(0, 64);
}

namespace {

void validate(const Config& c) {
  if (c.threads < 1 || c.threads > 64) throw ConfigError("--threads must be in [1, 64]");
  if (c.workers < 1 || c.workers > 64) throw ConfigError("--workers must be in [1, 64]");
  if (c.max_queued_requests < 1 || c.max_queued_requests > 10000)
    throw ConfigError("--max-queued-requests must be in [1, 10000]");
  if (c.max_body_bytes < 1024) throw ConfigError("--max-body-bytes must be at least 1024");
  if (c.max_header_bytes < 1024) throw ConfigError("--max-header-bytes must be at least 1024");
  for (const auto& [name, ms] : {std::pair{"--header-timeout-ms", c.header_timeout_ms},
                                 std::pair{"--body-idle-timeout-ms", c.body_idle_timeout_ms}})
    if (ms < 100 || ms > 3600000)
      throw ConfigError(std::string(name) + " must be in [100, 3600000]");
  if (c.import_timeout_s < 1 || c.import_timeout_s > 3600)
    throw ConfigError("--import-timeout-s must be in [1, 3600]");
  if (c.body_grace_ms < 0 || c.body_grace_ms > 3600000)
    throw ConfigError("--body-grace-ms must be in [0, 3600000]");
  if (c.max_connections < 8 || c.max_connections > 1000000)
    throw ConfigError("--max-connections must be in [8, 1000000]");
  if (c.max_inflight_body_bytes < c.max_body_bytes)
    throw ConfigError("--max-inflight-body-bytes must be at least --max-body-bytes (" +
                      std::to_string(c.max_body_bytes) + ")");
  if (c.data_dir.empty()) throw ConfigError("--data-dir must not be empty");
  if (!c.robot_id.empty() && !valid_robot_id(c.robot_id))
    throw ConfigError("--robot-id '" + c.robot_id +
                      "' must be 1 to 64 letters, digits, '.', '_' or '-'");
  if (c.tls_cert.empty() != c.tls_key.empty())
    throw ConfigError(c.tls_cert.empty() ? "--tls-key needs --tls-cert"
                                         : "--tls-cert needs --tls-key");
  if (!c.tls_client_ca.empty() && c.tls_cert.empty())
    throw ConfigError("--tls-client-ca needs --tls-cert and --tls-key (mutual TLS is HTTPS)");
  boost::system::error_code ec;
  const auto address = boost::asio::ip::make_address(c.bind_address, ec);
  if (ec) throw ConfigError("--bind '" + c.bind_address + "' is not an IP address");
  if (!address.is_loopback() && c.tls_cert.empty() && !c.insecure_http)
    throw ConfigError("--bind " + c.bind_address +
                      " is reachable from the network: give --tls-cert and --tls-key (HTTPS), "
                      "or --insecure-http to serve plain HTTP there (tokens and patient data in "
                      "clear text)");
}

}  // namespace

void apply_config_file(const std::filesystem::path& file, Config& c) {
  std::ifstream in(file);
  if (!in) throw ConfigError("cannot read config file " + file.string());
  json j;
  try {
    j = json::parse(in);
  } catch (const json::parse_error& e) {
    throw ConfigError(file.string() + ": not valid JSON: " + e.what());
  }
  if (!j.is_object()) throw ConfigError(file.string() + ": top level must be a JSON object");
  const auto base = file.parent_path();
  auto resolve = [&](const std::string& p) {
    std::filesystem::path path(p);
    return path.is_relative() ? base / path : path;
  };
  for (const auto& [key, value] : j.items()) {
    if (key == "bind")
      c.bind_address = get_string(value, key, file);
    else if (key == "port")
      c.port = get_number<uint16_t>(value, key, file, 0, 65535);
    else if (key == "data_dir")
      c.data_dir = resolve(get_string(value, key, file));
    else if (key == "web_root")
      c.web_root = resolve(get_string(value, key, file));
    else if (key == "plugin_dirs") {
      if (!value.is_array()) throw ConfigError(file.string() + ": 'plugin_dirs' must be an array");
      c.plugin_dirs.clear();
      for (const auto& d : value) c.plugin_dirs.push_back(resolve(get_string(d, key, file)));
    } else if (key == "max_body_bytes")
      c.max_body_bytes = get_number<uint64_t>(value, key, file, 1024, 1ull << 34);
    else if (key == "max_json_body_bytes")
      c.max_json_body_bytes = get_number<uint32_t>(value, key, file, 1024, 1u << 30);
    else if (key == "max_connections")
      c.max_connections = get_number<int>(value, key, file, 8, 1000000);
    else if (key == "max_inflight_body_bytes")
      c.max_inflight_body_bytes = get_number<uint64_t>(value, key, file, 1024, 1ull << 40);
    else if (key == "import_timeout_s")
      c.import_timeout_s = get_number<int>(value, key, file, 1, 3600);
    else if (key == "header_timeout_ms")
      c.header_timeout_ms = get_number<int>(value, key, file, 100, 3600000);
    else if (key == "body_idle_timeout_ms")
      c.body_idle_timeout_ms = get_number<int>(value, key, file, 100, 3600000);
    else if (key == "body_grace_ms")
      c.body_grace_ms = get_number<int>(value, key, file, 0, 3600000);
    else if (key == "min_body_bytes_per_s")
      c.min_body_bytes_per_s = get_number<uint64_t>(value, key, file, 0, 1ull << 40);
    else if (key == "max_header_bytes")
      c.max_header_bytes = get_number<uint32_t>(value, key, file, 1024, 1u << 20);
    else if (key == "threads")
      c.threads = get_number<int>(value, key, file, 1, 64);
    else if (key == "workers")
      c.workers = get_number<int>(value, key, file, 1, 64);
    else if (key == "max_queued_requests")
      c.max_queued_requests = get_number<int>(value, key, file, 1, 10000);
    else if (key == "cell_dir")
      c.cell_dir = resolve(get_string(value, key, file));
    else if (key == "log_level")
      c.log_level = get_string(value, key, file);
    else if (key == "igtl_port")
      c.igtl_port = get_number<uint16_t>(value, key, file, 0, 65535);
    else if (key == "igtl_bind")
      c.igtl_bind = get_string(value, key, file);
    else if (key == "database") {
      const std::string d = get_string(value, key, file);
      c.database = storage::is_postgres_url(d) ? d : resolve(d).string();
    } else if (key == "blob_dir")
      c.blob_dir = resolve(get_string(value, key, file));
    else if (key == "robot_id")
      c.robot_id = get_string(value, key, file);
    else if (key == "tls_cert")
      c.tls_cert = resolve(get_string(value, key, file));
    else if (key == "tls_key")
      c.tls_key = resolve(get_string(value, key, file));
    else if (key == "tls_client_ca")
      c.tls_client_ca = resolve(get_string(value, key, file));
    else if (key == "insecure_http") {
      if (!value.is_boolean())
        throw ConfigError(file.string() + ": 'insecure_http' must be true or false");
      c.insecure_http = value.get<bool>();
    } else
      throw ConfigError(file.string() + ": unknown key '" + key + "'");
  }
}

ParsedArgs parse_args(int argc, char** argv) {
  ParsedArgs out;
  Config& c = out.config;
  po::options_description opts("craniod options");
  // clang-format off
  opts.add_options()
      ("help,h", "print this help and exit")
      ("version", "print the version and exit")
      ("config,c", po::value<std::string>(), "JSON config file (flags override its keys)")
      ("bind", po::value<std::string>(), "address to listen on (default 127.0.0.1)")
      ("port,p", po::value<int>(), "TCP port (default 8080; 0 = any free port)")
      ("data-dir,d", po::value<std::string>(), "folder for the database and blobs (default ./data)")
      ("plugin-dir", po::value<std::vector<std::string>>()->composing(),
       "folder of plugin .so files (repeatable)")
      ("web-root", po::value<std::string>(), "folder of static UI files")
      ("max-body-bytes", po::value<uint64_t>(), "largest request body (default 256 MiB)")
      ("max-json-body-bytes", po::value<uint32_t>(), "largest JSON request body (default 8 MiB)")
      ("max-header-bytes", po::value<uint32_t>(), "largest request header block (default 16 KiB)")
      ("max-connections", po::value<int>(), "open connections at most (default 1000)")
      ("max-inflight-body-bytes", po::value<uint64_t>(),
       "request body bytes being received at once, all connections (default 1 GiB)")
      ("header-timeout-ms", po::value<int>(), "a request header must arrive whole within this (default 10000)")
      ("body-idle-timeout-ms", po::value<int>(), "longest pause inside a request body (default 15000)")
      ("body-grace-ms", po::value<int>(), "after this, a body must keep the minimum rate (default 10000)")
      ("min-body-bytes-per-s", po::value<uint64_t>(), "least average body rate (default 16384)")
      ("import-timeout-s", po::value<int>(), "an upload's parser is stopped after this (default 60)")
      ("threads", po::value<int>(), "I/O threads (default 2)")
      ("workers", po::value<int>(), "request worker threads (default 4)")
      ("max-queued-requests", po::value<int>(), "requests waiting for a worker before 503 (default 64)")
      ("cell-dir", po::value<std::string>(), "folder with the robot description iiwa14.urdf")
      ("log-level", po::value<std::string>(), "debug, info, warn or error (default info)")
      ("igtl-port", po::value<int>(), "OpenIGTLink port for 3D Slicer (default 18944; 0 = off)")
      ("igtl-bind", po::value<std::string>(), "OpenIGTLink address (default: that of --bind)")
      ("database", po::value<std::string>(),
       "the case store: a SQLite file (default <data-dir>/cranio.db) or a postgresql:// URL")
      ("blob-dir", po::value<std::string>(), "folder of content-addressed blobs (default <data-dir>/blobs)")
      ("robot-id", po::value<std::string>(), "this craniod's robot in the store (default: host name)")
      ("tls-cert", po::value<std::string>(), "PEM certificate chain: serve HTTPS and wss on --port")
      ("tls-key", po::value<std::string>(), "PEM private key of --tls-cert")
      ("tls-client-ca", po::value<std::string>(),
       "PEM CA bundle: require client certificates it signed (mutual TLS)")
      ("insecure-http", "allow plain HTTP on a --bind other than loopback")
      ("seed-phantom", "add the built-in phantom skull as a model when there is none")
      ("ready-file", po::value<std::string>(), "write the bound port here once listening")
      ("check-config", "check the configuration against this machine (folders, files, addresses), "
       "print what was found and exit: 0 usable, 2 not")
      ("initial-token-file", po::value<std::string>(),
       "on first start, also write the admin token here (mode 0600)");
  // clang-format on
  po::variables_map vm;
  try {
    po::store(po::command_line_parser(argc, argv).options(opts).run(), vm);
    po::notify(vm);
  } catch (const po::error& e) {
    throw ConfigError(std::string(e.what()) + " (see craniod --help)");
  }
  if (vm.count("help")) {
    std::ostringstream s;
    s << "craniod " << kVersion << " — the Cranio server\n\n" << opts;
    out.exit_now = true;
    out.message = s.str();
    return out;
  }
  if (vm.count("version")) {
    out.exit_now = true;
    out.message = std::string("craniod ") + kVersion + "\n";
    return out;
  }
  if (vm.count("config")) apply_config_file(vm["config"].as<std::string>(), c);
  if (vm.count("bind")) c.bind_address = vm["bind"].as<std::string>();
  if (vm.count("port")) {
    const int p = vm["port"].as<int>();
    if (p < 0 || p > 65535)
      throw ConfigError("--port must be in [0, 65535], got " + std::to_string(p));
    c.port = static_cast<uint16_t>(p);
  }
  if (vm.count("data-dir")) c.data_dir = vm["data-dir"].as<std::string>();
  if (vm.count("plugin-dir")) {
    c.plugin_dirs.clear();
    for (const auto& d : vm["plugin-dir"].as<std::vector<std::string>>())
      c.plugin_dirs.push_back(d);
  }
  if (vm.count("web-root")) c.web_root = vm["web-root"].as<std::string>();
  if (vm.count("max-body-bytes")) c.max_body_bytes = vm["max-body-bytes"].as<uint64_t>();
  if (vm.count("max-json-body-bytes"))
    c.max_json_body_bytes = vm["max-json-body-bytes"].as<uint32_t>();
  if (vm.count("max-header-bytes")) c.max_header_bytes = vm["max-header-bytes"].as<uint32_t>();
  if (vm.count("import-timeout-s")) c.import_timeout_s = vm["import-timeout-s"].as<int>();
  if (vm.count("header-timeout-ms")) c.header_timeout_ms = vm["header-timeout-ms"].as<int>();
  if (vm.count("body-idle-timeout-ms"))
    c.body_idle_timeout_ms = vm["body-idle-timeout-ms"].as<int>();
  if (vm.count("body-grace-ms")) c.body_grace_ms = vm["body-grace-ms"].as<int>();
  if (vm.count("min-body-bytes-per-s"))
    c.min_body_bytes_per_s = vm["min-body-bytes-per-s"].as<uint64_t>();
  if (vm.count("max-connections")) c.max_connections = vm["max-connections"].as<int>();
  if (vm.count("max-inflight-body-bytes"))
    c.max_inflight_body_bytes = vm["max-inflight-body-bytes"].as<uint64_t>();
  if (vm.count("threads")) c.threads = vm["threads"].as<int>();
  if (vm.count("workers")) c.workers = vm["workers"].as<int>();
  if (vm.count("max-queued-requests")) c.max_queued_requests = vm["max-queued-requests"].as<int>();
  if (vm.count("cell-dir")) c.cell_dir = vm["cell-dir"].as<std::string>();
  if (vm.count("log-level")) c.log_level = vm["log-level"].as<std::string>();
  if (vm.count("igtl-port")) {
    const int p = vm["igtl-port"].as<int>();
    if (p < 0 || p > 65535)
      throw ConfigError("--igtl-port must be in [0, 65535] (0 = off), got " + std::to_string(p));
    c.igtl_port = static_cast<uint16_t>(p);
  }
  if (vm.count("igtl-bind")) c.igtl_bind = vm["igtl-bind"].as<std::string>();
  if (vm.count("database")) c.database = vm["database"].as<std::string>();
  if (vm.count("blob-dir")) c.blob_dir = vm["blob-dir"].as<std::string>();
  if (vm.count("robot-id")) c.robot_id = vm["robot-id"].as<std::string>();
  if (vm.count("tls-cert")) c.tls_cert = vm["tls-cert"].as<std::string>();
  if (vm.count("tls-key")) c.tls_key = vm["tls-key"].as<std::string>();
  if (vm.count("tls-client-ca")) c.tls_client_ca = vm["tls-client-ca"].as<std::string>();
  if (vm.count("insecure-http")) c.insecure_http = true;
  if (vm.count("seed-phantom")) c.seed_phantom = true;
  if (vm.count("check-config")) out.check_only = true;
  if (vm.count("ready-file")) c.ready_file = vm["ready-file"].as<std::string>();
  if (vm.count("initial-token-file"))
    c.initial_token_file = vm["initial-token-file"].as<std::string>();
  apply_installed_defaults(c);
  validate(c);
  return out;
}

void apply_installed_defaults(Config& c) {
  std::error_code ec;
  const auto plugins = installed_plugin_dir(), web = installed_web_root();
  if (c.plugin_dirs.empty() && !plugins.empty() && std::filesystem::is_directory(plugins, ec))
    c.plugin_dirs.push_back(plugins);
  if (c.web_root.empty() && !web.empty() && std::filesystem::exists(web / "index.html", ec))
    c.web_root = web;
}

}  // namespace cranio::server
