#include "child_process.h"

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <thread>

#include "util/hash.h"

extern char** environ;

namespace cranio::server {

std::string ChildOutcome::describe() const {
  switch (end) {
    case End::kSignalled:
      return std::string("crashed (") + strsignal(code) + ")";
    case End::kTimedOut:
      return "took longer than its time limit";
    case End::kExited:
      break;
  }
  return "exited with " + std::to_string(code);
}

ChildFiles::ChildFiles(const std::filesystem::path& dir, const std::string& stem)
    : in(dir / (stem + ".in")), out(dir / (stem + ".out")) {
  std::filesystem::create_directories(dir);
}

ChildFiles::~ChildFiles() {
  std::error_code ec;
  std::filesystem::remove(in, ec);
  std::filesystem::remove(out, ec);
}

bool ChildFiles::write_input(std::string_view bytes) const {
  std::ofstream file(in, std::ios::binary);
  file.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  return static_cast<bool>(file);
}

ChildLimits import_limits(int timeout_s) {
  ChildLimits limits;
  limits.timeout_s = timeout_s;
  limits.max_cpu_seconds = timeout_s;
  return limits;
}

ChildOutcome run_child(const std::vector<std::string>& args, const ChildLimits& limits) {
  const auto err_file =
      std::filesystem::temp_directory_path() / ("craniod-child-" + random_hex(8) + ".err");
  std::vector<std::string> all = {"craniod"};
  all.insert(all.end(), args.begin(), args.end());
  all.push_back(std::to_string(limits.max_address_space_bytes));
  all.push_back(std::to_string(limits.max_cpu_seconds));
  std::vector<char*> argv;
  for (const auto& a : all) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, STDIN_FILENO, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, "/dev/null", O_WRONLY, 0);
  posix_spawn_file_actions_addopen(&actions, STDERR_FILENO, err_file.c_str(),
                                   O_WRONLY | O_CREAT | O_TRUNC, 0600);
  pid_t pid = -1;
  const int rc =
      posix_spawn(&pid, limits.executable.c_str(), &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  if (rc != 0) throw std::runtime_error(std::string("cannot start a child: ") + std::strerror(rc));
  ChildOutcome out;
  int status = 0;
  const auto until =
      std::chrono::steady_clock::now() + std::chrono::duration<double>(limits.timeout_s);
  for (;;) {
    if (waitpid(pid, &status, WNOHANG) == pid) break;
    if (std::chrono::steady_clock::now() > until) {
      kill(pid, SIGKILL);
      waitpid(pid, &status, 0);
      out.end = ChildOutcome::End::kTimedOut;
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  if (out.end != ChildOutcome::End::kTimedOut) {
    if (WIFSIGNALED(status)) {
      out.end = ChildOutcome::End::kSignalled;
      out.code = WTERMSIG(status);
    } else {
      out.code = WEXITSTATUS(status);
    }
  }
  std::ifstream in(err_file);
  std::ostringstream text;
  text << in.rdbuf();
  std::string why = text.str();
  while (!why.empty() && (why.back() == '\n' || why.back() == '\r')) why.pop_back();
  // A library's own complaints come first; the child's reason is the last line.
  const size_t nl = why.rfind('\n');
  out.stderr_ = nl == std::string::npos ? why : why.substr(nl + 1);
  std::error_code ec;
  std::filesystem::remove(err_file, ec);
  return out;
}

void apply_child_limits(int argc, char** argv) {
  // posix_spawn hands down every descriptor without close-on-exec (asio's sockets, the data
  // folder's lock): a child must not keep a client's connection or the lock alive.
  close_range(3, ~0U, 0);
  const rlim_t as = std::stoull(argv[argc - 2]);
  const rlim_t cpu = std::stoull(argv[argc - 1]);
  const rlimit as_limit{as, as};
  const rlimit cpu_limit{cpu, cpu};
  setrlimit(RLIMIT_AS, &as_limit);
  setrlimit(RLIMIT_CPU, &cpu_limit);
}

}  // namespace cranio::server
