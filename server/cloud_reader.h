// Point clouds are read in a child process. PCL's PCD reader segfaults on some malformed
// headers (found by fuzz_point_cloud; it is not our code to fix): in craniod, which also
// runs the control loop, a crash there would take the robot's safe state with it. The child
// is craniod itself (/proc/self/exe --read-cloud-child), under an address-space and CPU
// limit; a crash, a limit or a timeout becomes a 422 "bad_cloud" naming what happened.
#pragma once

#include <filesystem>
#include <string_view>

#include "registration/point_cloud.h"

namespace cranio::server {

struct CloudReaderLimits {
  uint64_t max_address_space_bytes = 4ull << 30;
  int max_cpu_seconds = 60;
  double timeout_s = 90.0;
  // The craniod binary to run as the child: this process, unless a test says otherwise.
  std::string executable = "/proc/self/exe";
};

// Throws registration::RegistrationError ("bad_cloud") for every way the read can fail.
registration::Cloud read_cloud_in_child(std::string_view bytes, registration::CloudUnit unit,
                                        const std::filesystem::path& scratch_dir,
                                        const CloudReaderLimits& limits = {});

// The child's side: craniod --read-cloud-child IN m|mm OUT ADDRESS_SPACE CPU_S. Returns the
// exit code (0: OUT holds the points; 2: stderr holds the reason).
int cloud_reader_child_main(int argc, char** argv);
inline constexpr const char* kCloudReaderFlag = "--read-cloud-child";

}  // namespace cranio::server
