// craniod: the Cranio server. See README.md and `craniod --help`.
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <boost/asio/signal_set.hpp>
#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iostream>
#include <thread>

#include "app.h"
#include "cloud_reader.h"
#include "config.h"
#include "config_check.h"
#include "cranio/version.h"
#include "http/http_server.h"
#include "http/tls_context.h"
#include "igtl/igtl_server.h"
#include "log.h"
#include "model_import_child.h"

namespace {

using namespace cranio;
using namespace cranio::server;

// Writes `text` to `file` so that a reader never sees a partial file.
// The file is created with `mode` (O_EXCL on a fresh temporary name): a secret is never
// readable by others, not even between open and chmod.
void write_file_atomically(const std::filesystem::path& file, const std::string& text,
                           mode_t mode) {
  if (file.has_parent_path()) std::filesystem::create_directories(file.parent_path());
  const auto tmp = file.string() + ".tmp";
  ::unlink(tmp.c_str());
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, mode);
  if (fd < 0) throw std::runtime_error("cannot write " + tmp + ": " + std::strerror(errno));
  ::fchmod(fd, mode);  // exactly `mode`, whatever the umask
  size_t done = 0;
  while (done < text.size()) {
    const ssize_t n = ::write(fd, text.data() + done, text.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      ::close(fd);
      throw std::runtime_error("cannot write " + tmp + ": " + std::strerror(errno));
    }
    done += static_cast<size_t>(n);
  }
  ::fsync(fd);
  ::close(fd);
  std::filesystem::rename(tmp, file);
}

int run(int argc, char** argv) {
  ParsedArgs args;
  try {
    args = parse_args(argc, argv);
  } catch (const ConfigError& e) {
    std::cerr << "craniod: error: " << e.what() << "\n";
    return 2;
  }
  if (args.exit_now) {
    std::cout << args.message;
    return args.exit_code;
  }
  Config config = args.config;
  if (args.check_only) {
    const ConfigCheck check = check_config(config);
    for (const auto& n : check.notes) std::cout << "craniod: ok: " << n << "\n";
    for (const auto& p : check.problems) std::cerr << "craniod: config: " << p << "\n";
    std::cout << (check.problems.empty() ? "craniod: the configuration is usable\n"
                                         : "craniod: the configuration is NOT usable\n");
    return check.problems.empty() ? 0 : 2;
  }
  log::Level level;
  if (!log::parse_level(config.log_level, &level)) {
    std::cerr << "craniod: error: --log-level must be debug, info, warn or error\n";
    return 2;
  }
  log::set_min_level(level);

  std::unique_ptr<App> app;
  try {
    app = std::make_unique<App>(config);
  } catch (const std::exception& e) {
    log::error("server.start_failed", {{"reason", e.what()}});
    std::cerr << "craniod: error: " << e.what() << "\n";
    return 1;
  }
  if (auto secret = app->bootstrap_admin_token()) {
    // Printed once: only its hash is stored.
    std::cout << "craniod: first start: created an admin token (shown only now):\n  " << *secret
              << "\n"
              << std::flush;
    if (!config.initial_token_file.empty())
      write_file_atomically(config.initial_token_file, *secret + "\n", 0600);
  }

  try {
    app->seed_phantom_model();
  } catch (const std::exception& e) {
    log::error("model.seed_failed", {{"reason", e.what()}});
  }

  // Navigation before HTTP: a session created by the first request already streams.
  std::shared_ptr<IgtlServer> igtl;
  if (config.igtl_port != 0) {
    const std::string at = config.igtl_bind.empty() ? config.bind_address : config.igtl_bind;
    try {
      igtl = std::make_shared<IgtlServer>(at, config.igtl_port);
    } catch (const std::exception& e) {
      log::error("server.start_failed", {{"reason", e.what()}});
      std::cerr << "craniod: error: " << e.what() << " (--igtl-port 0 turns it off)\n";
      return 1;
    }
    app->sessions().set_navigation_feed(igtl);
    log::info("igtl.listening", {{"address", at}, {"port", igtl->bound_port()}});
  }

  std::shared_ptr<boost::asio::ssl::context> tls;
  if (!config.tls_cert.empty()) {
    try {
      tls = make_tls_context({config.tls_cert, config.tls_key, config.tls_client_ca});
      log::info("tls.ready", {{"certificate", describe_certificate(config.tls_cert)},
                              {"client_certificates", !config.tls_client_ca.empty()}});
    } catch (const TlsError& e) {
      log::error("server.start_failed", {{"reason", e.what()}});
      std::cerr << "craniod: error: " << e.what() << "\n";
      return 1;
    }
  }
  HttpServer server(*app,
                    {config.max_body_bytes, config.max_header_bytes, config.max_connections,
                     config.max_inflight_body_bytes},
                    {std::chrono::milliseconds(config.header_timeout_ms),
                     std::chrono::milliseconds(config.body_idle_timeout_ms),
                     std::chrono::milliseconds(config.body_grace_ms), config.min_body_bytes_per_s},
                    tls);
  try {
    server.listen(config.bind_address, config.port);
  } catch (const std::exception& e) {
    log::error("server.start_failed", {{"reason", e.what()}});
    std::cerr << "craniod: error: " << e.what() << "\n";
    return 1;
  }
  // Stopping: the robot first. Every session stops now (the loop ends at its next cycle and
  // the hardware is safe-stopped) and its record is written, while the server still answers
  // (an e-stop included); only then does HTTP shut down.
  std::thread stopper;
  boost::asio::signal_set signals(server.io_context(), SIGINT, SIGTERM);
  signals.async_wait([&](const boost::system::error_code& ec, int signal_number) {
    if (ec) return;
    log::info("server.stopping", {{"signal", signal_number}});
    stopper = std::thread([&] {
      app->sessions().shutdown(std::chrono::seconds(5));
      app->hub().close_all();
      server.stop();
    });
  });

  log::info("server.listening", {{"address", config.bind_address},
                                 {"port", server.bound_port()},
                                 {"scheme", tls ? "https" : "http"},
                                 {"version", kVersion},
                                 {"data_dir", config.data_dir.string()},
                                 {"store", app->store_location()},
                                 {"robot_id", app->robot_id()},
                                 {"plugins_loaded", app->plugins().loaded().size()},
                                 {"plugins_refused", app->plugins().refused().size()}});
  if (!config.ready_file.empty())
    write_file_atomically(config.ready_file, std::to_string(server.bound_port()) + "\n", 0644);

  server.run(config.threads);
  if (stopper.joinable()) stopper.join();
  log::info("server.stopped");
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  // Children started by craniod itself to parse untrusted files (see child_process.h).
  if (argc > 1 && std::strcmp(argv[1], cranio::server::kCloudReaderFlag) == 0)
    return cranio::server::cloud_reader_child_main(argc, argv);
  if (argc > 1 && std::strcmp(argv[1], cranio::server::kModelImportFlag) == 0)
    return cranio::server::model_import_child_main(argc, argv);
  // A full disk or a file-size limit must fail a write (EFBIG), not kill the process mid-cut.
  std::signal(SIGXFSZ, SIG_IGN);
  std::signal(SIGPIPE, SIG_IGN);
  return run(argc, argv);
}
