#include "craniod_process.h"

#include "../unit/test_database.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <thread>

namespace cranio::testing {
namespace fs = std::filesystem;

namespace {

std::string read_all(const fs::path& p) {
  std::ifstream in(p);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

}  // namespace

long proc_status_mib(pid_t pid, const std::string& field) {
  std::ifstream status("/proc/" + std::to_string(pid) + "/status");
  const std::string key = field + ":";
  std::string line;
  while (std::getline(status, line))
    if (line.rfind(key, 0) == 0) return std::stol(line.substr(key.size())) / 1024;
  return -1;
}

std::vector<std::string> standard_args(const fs::path& web_root) {
  return {"--plugin-dir",
          CRANIO_FIXTURE_DIR,
          "--plugin-dir",
          CRANIO_PLUGIN_DIR,
          "--web-root",
          web_root.string(),
          "--max-body-bytes",
          "1048576",
          "--max-json-body-bytes",
          "65536",
          "--max-header-bytes",
          "8192"};
}

Craniod::Craniod(fs::path data_dir, std::vector<std::string> extra_args,
                 std::optional<uint64_t> file_size_limit_bytes)
    : data_dir_(std::move(data_dir)), log_dir_(data_dir_.parent_path() / "logs") {
  fs::create_directories(log_dir_);
  const fs::path ready = log_dir_ / "ready";
  fs::remove(ready);
  std::vector<std::string> args = {CRANIOD_PATH,   "--data-dir",   data_dir_.string(),
                                   "--ready-file", ready.string(), "--log-level",
                                   "debug"};
  if (std::find(extra_args.begin(), extra_args.end(), "--port") == extra_args.end())
    args.insert(args.end(), {"--port", "0"});
  // Tests run side by side: OpenIGTLink's fixed default port only where a test asks for it.
  if (std::find(extra_args.begin(), extra_args.end(), "--igtl-port") == extra_args.end())
    args.insert(args.end(), {"--igtl-port", "0"});
  // Under tests/postgres/run_on_postgres.sh every craniod's store is a PostgreSQL database of
  // its own (named from its data folder, so a restart finds its data again).
  if (testing_postgres() &&
      std::find(extra_args.begin(), extra_args.end(), "--database") == extra_args.end())
    args.insert(args.end(), {"--database", test_database(data_dir_)});
  args.insert(args.end(), extra_args.begin(), extra_args.end());
  const fs::path out = log_dir_ / "stdout.log", err = log_dir_ / "stderr.log";
  pid_ = fork();
  if (pid_ < 0) throw std::runtime_error("fork failed");
  if (pid_ == 0) {
    const int o = ::open(out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    const int e = ::open(err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    dup2(o, 1);
    dup2(e, 2);
    if (file_size_limit_bytes) {
      const rlimit l{*file_size_limit_bytes, *file_size_limit_bytes};
      setrlimit(RLIMIT_FSIZE, &l);
    }
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    execv(argv[0], argv.data());
    _exit(127);
  }
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  while (!fs::exists(ready)) {
    if (!running() || std::chrono::steady_clock::now() > deadline)
      throw std::runtime_error("craniod did not start:\n" + stderr_text());
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  port_ = static_cast<uint16_t>(std::stoi(read_all(ready)));
  const std::string text = stdout_text();
  const auto at = text.find("cranio_");
  if (at != std::string::npos) admin_token_ = text.substr(at, text.find('\n', at) - at);
}

Craniod::~Craniod() {
  if (pid_ > 0) stop(SIGKILL, 5);
}

bool Craniod::running() {
  if (pid_ <= 0) return false;
  int status = 0;
  const pid_t r = waitpid(pid_, &status, WNOHANG);
  if (r == pid_) {
    pid_ = -1;
    return false;
  }
  return true;
}

int Craniod::stop(int signal, double timeout_s) {
  if (pid_ <= 0) return -1;
  ::kill(pid_, signal);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (std::chrono::steady_clock::now() < deadline) {
    int status = 0;
    if (waitpid(pid_, &status, WNOHANG) == pid_) {
      pid_ = -1;
      return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  ::kill(pid_, SIGKILL);
  waitpid(pid_, nullptr, 0);
  pid_ = -1;
  return -1;
}

std::string Craniod::stdout_text() const {
  return read_all(log_dir_ / "stdout.log");
}
std::string Craniod::stderr_text() const {
  return read_all(log_dir_ / "stderr.log");
}

}  // namespace cranio::testing
