// Point clouds are read in a child craniod (child_process.h). PCL's PCD reader segfaults on
// some malformed headers (found by fuzz_point_cloud; not our code to fix): in craniod, which
// also runs the control loop, a crash there would take the robot's safe state with it.
#pragma once

#include <filesystem>
#include <string_view>

#include "child_process.h"
#include "registration/point_cloud.h"

namespace cranio::server {

// Throws registration::RegistrationError ("bad_cloud") for every way the read can fail:
// a refusal, a crash, a limit, the timeout.
registration::Cloud read_cloud_in_child(std::string_view bytes, registration::CloudUnit unit,
                                        const std::filesystem::path& scratch_dir,
                                        const ChildLimits& limits = {});

// craniod --read-cloud-child IN m|mm OUT AS CPU. Returns the exit code (0: OUT holds the
// points; 2: the last line of stderr is the reason).
int cloud_reader_child_main(int argc, char** argv);
inline constexpr const char* kCloudReaderFlag = "--read-cloud-child";

}  // namespace cranio::server
