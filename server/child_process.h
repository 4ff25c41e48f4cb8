// Runs craniod itself as a child (/proc/self/exe with a child-mode flag) under resource
// limits, for parsers that must not take the control loop down with them: third-party
// readers that crash (PCL) or loop forever (assimp) on hostile files. The child sets its own
// limits (address space, CPU) on start; the parent kills it at the timeout.
#pragma once

#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

namespace cranio::server {

struct ChildLimits {
  uint64_t max_address_space_bytes = 4ull << 30;
  int max_cpu_seconds = 60;
  double timeout_s = 90.0;
  // The craniod binary to run: this process, unless a test says otherwise.
  std::string executable = "/proc/self/exe";
};

// The file a child reads and the one it writes, `<dir>/<stem>.in|.out`; both removed when this
// goes out of scope.
struct ChildFiles {
  ChildFiles(const std::filesystem::path& dir, const std::string& stem);
  ~ChildFiles();
  ChildFiles(const ChildFiles&) = delete;
  ChildFiles& operator=(const ChildFiles&) = delete;
  // Writes the input; false if it cannot be written (the caller says why, in its own terms).
  bool write_input(std::string_view bytes) const;
  std::filesystem::path in, out;
};

struct ChildOutcome {
  enum class End { kExited, kSignalled, kTimedOut } end = End::kExited;
  int code = 0;                  // the exit code, or the signal
  std::string stderr_;           // its last line: the reason, by convention
  std::string describe() const;  // "crashed (Segmentation fault)", "took longer than 90 s", …
};

// The limits for a parser of uploads: the configured time, 60 s of CPU, 4 GiB.
ChildLimits import_limits(int timeout_s);

// `args` follow the program name; the limits are appended as the last two arguments.
// Throws std::runtime_error if the child cannot be started.
ChildOutcome run_child(const std::vector<std::string>& args, const ChildLimits& limits);

// The child's side: applies the two limits run_child() appended (argv[argc-2], argv[argc-1]).
void apply_child_limits(int argc, char** argv);

}  // namespace cranio::server
