#include "cloud_reader.h"

#include <cstring>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>

#include "util/hash.h"

namespace cranio::server {
namespace {

namespace fs = std::filesystem;
using registration::RegistrationError;

}  // namespace

registration::Cloud read_cloud_in_child(std::string_view bytes, registration::CloudUnit unit,
                                        const fs::path& scratch_dir, const ChildLimits& limits) {
  const ChildFiles files(scratch_dir, "cloud-" + random_hex(8));
  if (!files.write_input(bytes))
    throw RegistrationError("io_error", "cannot write a scratch file for the cloud");
  const ChildOutcome child =
      run_child({kCloudReaderFlag, files.in.string(),
                 unit == registration::CloudUnit::kMetre ? "m" : "mm", files.out.string()},
                limits);
  if (child.end != ChildOutcome::End::kExited)
    throw RegistrationError("bad_cloud",
                            "the cloud file's reader " + child.describe() +
                                ": the file is malformed; nothing was stored",
                            {{"reader", child.describe()}});
  if (child.code != 0)
    throw RegistrationError("bad_cloud",
                            child.stderr_.empty() ? "the cloud could not be read" : child.stderr_);
  std::ifstream in(files.out, std::ios::binary);
  uint64_t n = 0;
  in.read(reinterpret_cast<char*>(&n), sizeof n);
  registration::Cloud cloud(in ? n : 0);
  in.read(reinterpret_cast<char*>(cloud.data()->data()),
          static_cast<std::streamsize>(cloud.size() * 3 * sizeof(double)));
  if (!in || cloud.empty())
    throw RegistrationError("bad_cloud", "the cloud reader's output is truncated");
  return cloud;
}

int cloud_reader_child_main(int argc, char** argv) {
  if (argc != 7) {
    std::cerr << "usage: craniod " << kCloudReaderFlag << " IN m|mm OUT AS CPU\n";
    return 2;
  }
  apply_child_limits(argc, argv);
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
