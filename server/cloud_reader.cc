#include "cloud_reader.h"

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstring>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "util/hash.h"

extern char** environ;

namespace cranio::server {
namespace {

namespace fs = std::filesystem;
using registration::RegistrationError;

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// Removes the scratch files whatever happens.
struct ScratchFiles {
  fs::path in, out, err;
  ~ScratchFiles() {
    std::error_code ec;
    for (const auto& f : {in, out, err}) fs::remove(f, ec);
  }
};

}  // namespace

registration::Cloud read_cloud_in_child(std::string_view bytes, registration::CloudUnit unit,
                                        const fs::path& scratch_dir,
                                        const CloudReaderLimits& limits) {
  fs::create_directories(scratch_dir);
  const std::string stem = "cloud-" + random_hex(8);
  ScratchFiles files{scratch_dir / (stem + ".in"), scratch_dir / (stem + ".out"),
                     scratch_dir / (stem + ".err")};
  {
    std::ofstream out(files.in, std::ios::binary);
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    if (!out) throw RegistrationError("io_error", "cannot write a scratch file for the cloud");
  }
  const std::vector<std::string> args = {"craniod",
                                         kCloudReaderFlag,
                                         files.in.string(),
                                         unit == registration::CloudUnit::kMetre ? "m" : "mm",
                                         files.out.string(),
                                         std::to_string(limits.max_address_space_bytes),
                                         std::to_string(limits.max_cpu_seconds)};
  std::vector<char*> argv;
  for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, STDIN_FILENO, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, "/dev/null", O_WRONLY, 0);
  posix_spawn_file_actions_addopen(&actions, STDERR_FILENO, files.err.c_str(),
                                   O_WRONLY | O_CREAT | O_TRUNC, 0600);
  pid_t pid = -1;
  const int rc =
      posix_spawn(&pid, limits.executable.c_str(), &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  if (rc != 0)
    throw RegistrationError("io_error",
                            std::string("cannot start the cloud reader: ") + std::strerror(rc));
  int status = 0;
  const auto until =
      std::chrono::steady_clock::now() + std::chrono::duration<double>(limits.timeout_s);
  for (;;) {
    const pid_t done = waitpid(pid, &status, WNOHANG);
    if (done == pid) break;
    if (std::chrono::steady_clock::now() > until) {
      kill(pid, SIGKILL);
      waitpid(pid, &status, 0);
      throw RegistrationError("bad_cloud", "reading the cloud took longer than " +
                                               std::to_string(limits.timeout_s) + " s");
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  if (WIFSIGNALED(status))
    throw RegistrationError("bad_cloud",
                            std::string("the cloud file crashed its reader (") +
                                strsignal(WTERMSIG(status)) +
                                "): it is malformed; nothing was stored",
                            {{"signal", WTERMSIG(status)}});
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    std::string why = slurp(files.err);
    while (!why.empty() && (why.back() == '\n' || why.back() == '\r')) why.pop_back();
    // PCL's own complaints come first; the reader's reason is the last line.
    const size_t nl = why.rfind('\n');
    if (nl != std::string::npos) why = why.substr(nl + 1);
    throw RegistrationError("bad_cloud", why.empty() ? "the cloud could not be read" : why);
  }
  const std::string out = slurp(files.out);
  uint64_t n = 0;
  if (out.size() < sizeof n) throw RegistrationError("bad_cloud", "the cloud reader wrote nothing");
  std::memcpy(&n, out.data(), sizeof n);
  if (out.size() != sizeof n + n * 3 * sizeof(double))
    throw RegistrationError("bad_cloud", "the cloud reader's output is truncated");
  registration::Cloud cloud(n);
  std::memcpy(cloud.data()->data(), out.data() + sizeof n, n * 3 * sizeof(double));
  return cloud;
}

int cloud_reader_child_main(int argc, char** argv) {
  if (argc != 7) {
    std::cerr << "usage: craniod " << kCloudReaderFlag << " IN m|mm OUT ADDRESS_SPACE CPU_S\n";
    return 2;
  }
  const rlimit as{std::stoull(argv[5]), std::stoull(argv[5])};
  const rlimit cpu{std::stoull(argv[6]), std::stoull(argv[6])};
  setrlimit(RLIMIT_AS, &as);
  setrlimit(RLIMIT_CPU, &cpu);
  try {
    const auto unit = std::string(argv[3]) == "m" ? registration::CloudUnit::kMetre
                                                  : registration::CloudUnit::kMillimetre;
    const registration::Cloud cloud = registration::read_cloud_file(argv[2], unit);
    std::ofstream out(argv[4], std::ios::binary | std::ios::trunc);
    const uint64_t n = cloud.size();
    out.write(reinterpret_cast<const char*>(&n), sizeof n);
    out.write(reinterpret_cast<const char*>(cloud.data()->data()),
              static_cast<std::streamsize>(n * 3 * sizeof(double)));
    if (!out) {
      std::cerr << "cannot write the points read\n";
      return 2;
    }
    return 0;
  } catch (const std::bad_alloc&) {
    std::cerr << "the cloud needs more memory than its reader may use\n";
  } catch (const std::exception& e) {
    std::cerr << e.what() << "\n";
  }
  return 2;
}

}  // namespace cranio::server
