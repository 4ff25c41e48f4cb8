// Model uploads are parsed in a child craniod (child_process.h): assimp loops forever on
// some malformed PLY headers (a 183-byte file, found by fuzz_model_import), and VTK and
// libzip read whatever a header says. A hang, a crash or a limit in the child is a 422; the
// server's worker gets its thread back at the timeout.
#pragma once

#include <string_view>

#include "child_process.h"
#include "geometry/model_import.h"

namespace cranio::server {

// What geometry::import_model() returns, or its ImportError (codes as documented there, and
// "import_failed" for a child that crashed, ran out of a limit or out of time).
geometry::ImportedModel import_model_in_child(std::string_view bytes, const std::string& file_name,
                                              const std::string& media_type,
                                              const geometry::ImportOptions& options,
                                              const ChildLimits& limits = {});

// craniod --import-model-child IN NAME MEDIA UNIT ISO_HU OUT AS CPU.
int model_import_child_main(int argc, char** argv);
inline constexpr const char* kModelImportFlag = "--import-model-child";

}  // namespace cranio::server
