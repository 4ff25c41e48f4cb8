// Runs the real craniod binary for a test: a fresh data folder, port 0, and the bound port
// read back from --ready-file.
#pragma once

#include <sys/types.h>

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace cranio::testing {

class Craniod {
 public:
  // Starts craniod with `data_dir` (kept between restarts if the caller reuses it) and extra
  // flags; waits until it listens. Throws std::runtime_error with its stderr if it does not.
  // `file_size_limit_bytes`: RLIMIT_FSIZE of the process (a disk that fills up).
  Craniod(std::filesystem::path data_dir, std::vector<std::string> extra_args = {},
          std::optional<uint64_t> file_size_limit_bytes = std::nullopt);
  ~Craniod();
  Craniod(const Craniod&) = delete;
  Craniod& operator=(const Craniod&) = delete;

  uint16_t port() const { return port_; }
  // The admin token printed on first start; empty if none was printed.
  const std::string& admin_token() const { return admin_token_; }
  // Sends `signal` and waits up to `timeout_s`; returns the exit code, or -1 on timeout
  // (then the process is killed).
  int stop(int signal, double timeout_s = 10.0);
  bool running();
  std::string stdout_text() const;
  std::string stderr_text() const;
  pid_t pid() const { return pid_; }

 private:
  std::filesystem::path data_dir_;
  std::filesystem::path log_dir_;
  pid_t pid_ = -1;
  uint16_t port_ = 0;
  std::string admin_token_;
};

// A memory figure of a process from /proc/<pid>/status ("VmRSS", "VmHWM"), in MiB; -1 if
// absent.
long proc_status_mib(pid_t pid, const std::string& field);

// Default flags used by most tests: the contract fixtures and real plugins, a small UI root,
// and limits small enough to test cheaply.
std::vector<std::string> standard_args(const std::filesystem::path& web_root);

}  // namespace cranio::testing
