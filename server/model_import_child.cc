#include "model_import_child.h"

#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>

#include "util/hash.h"

namespace cranio::server {
namespace {

namespace fs = std::filesystem;
using geometry::ImportError;
using nlohmann::json;

// OUT: [u64 n][n bytes of JSON][u64 v][v × 3 doubles][u64 t][t × 3 uint32]. The JSON holds
// kind, format, scale_to_mm and volume, or {"error": {code, message, details}}.
void write_result(const fs::path& file, const json& meta, const geometry::TriangleMesh* mesh) {
  std::ofstream out(file, std::ios::binary | std::ios::trunc);
  // Header strings (a series' description in Latin-1) need not be UTF-8: replaced, not thrown.
  const std::string text = meta.dump(-1, ' ', false, json::error_handler_t::replace);
  auto u64 = [&](uint64_t v) { out.write(reinterpret_cast<const char*>(&v), sizeof v); };
  u64(text.size());
  out.write(text.data(), static_cast<std::streamsize>(text.size()));
  u64(mesh ? mesh->vertices_mm.size() : 0);
  if (mesh)
    for (const auto& v : mesh->vertices_mm) out.write(reinterpret_cast<const char*>(v.data()), 24);
  u64(mesh ? mesh->triangles.size() : 0);
  if (mesh)
    for (const auto& t : mesh->triangles) out.write(reinterpret_cast<const char*>(t.data()), 12);
}

}  // namespace

geometry::ImportedModel import_model_in_child(std::string_view bytes, const std::string& file_name,
                                              const std::string& media_type,
                                              const geometry::ImportOptions& options,
                                              const ChildLimits& limits) {
  const ChildFiles files(fs::temp_directory_path(), "craniod-import-" + random_hex(8));
  if (!files.write_input(bytes))
    throw ImportError("parse_failed", "cannot write a scratch file for the import");
  std::ostringstream iso;
  iso.precision(17);
  iso << options.iso_hu;
  const ChildOutcome child = run_child(
      {kModelImportFlag, files.in.string(), file_name, media_type, options.unit.value_or("-"),
       iso.str(), options.series_uid.empty() ? "-" : options.series_uid, files.out.string()},
      limits);
  if (child.end != ChildOutcome::End::kExited || child.code != 0)
    throw ImportError("import_failed",
                      "the importer " + child.describe() + (child.stderr_.empty() ? "" : ": ") +
                          child.stderr_ + "; the file is malformed or too demanding",
                      {{"importer", child.describe()}});
  std::ifstream in(files.out, std::ios::binary);
  auto u64 = [&] {
    uint64_t v = 0;
    in.read(reinterpret_cast<char*>(&v), sizeof v);
    return v;
  };
  std::string text(u64(), '\0');
  in.read(text.data(), static_cast<std::streamsize>(text.size()));
  const json meta = json::parse(text, nullptr, false);
  if (!in || meta.is_discarded())
    throw ImportError("import_failed", "the importer's output is truncated");
  if (meta.contains("error"))
    throw ImportError(meta["error"]["code"], meta["error"]["message"].get<std::string>(),
                      meta["error"]["details"]);
  geometry::ImportedModel model;
  model.kind = meta["kind"];
  model.format = meta["format"];
  model.scale_to_mm = meta["scale_to_mm"];
  model.volume = meta["volume"];
  model.patient = meta.value("patient", json());
  model.mesh.vertices_mm.resize(u64());
  for (auto& v : model.mesh.vertices_mm) in.read(reinterpret_cast<char*>(v.data()), 24);
  model.mesh.triangles.resize(u64());
  for (auto& t : model.mesh.triangles) in.read(reinterpret_cast<char*>(t.data()), 12);
  if (!in) throw ImportError("import_failed", "the importer's output is truncated");
  return model;
}

int model_import_child_main(int argc, char** argv) {
  if (argc != 11) {
    std::cerr << "usage: craniod " << kModelImportFlag
              << " IN NAME MEDIA UNIT ISO_HU SERIES OUT AS CPU\n";
    return 2;
  }
  apply_child_limits(argc, argv);
  const fs::path out = argv[8];
  try {
    std::ifstream in(argv[2], std::ios::binary);
    std::ostringstream bytes;
    bytes << in.rdbuf();
    geometry::ImportOptions options;
    if (std::string(argv[5]) != "-") options.unit = argv[5];
    options.iso_hu = std::stod(argv[6]);
    if (std::string(argv[7]) != "-") options.series_uid = argv[7];
    const auto model = geometry::import_model(bytes.str(), argv[3], argv[4], options);
    write_result(out,
                 {{"kind", model.kind},
                  {"format", model.format},
                  {"scale_to_mm", model.scale_to_mm},
                  {"volume", model.volume},
                  {"patient", model.patient}},
                 &model.mesh);
    return 0;
  } catch (const ImportError& e) {
    write_result(out,
                 {{"error", {{"code", e.code()}, {"message", e.what()}, {"details", e.details()}}}},
                 nullptr);
    return 0;
  } catch (const std::bad_alloc&) {
    std::cerr << "the model needs more memory than its importer may use\n";
  } catch (const std::exception& e) {
    std::cerr << e.what() << "\n";
  }
  return 2;
}

}  // namespace cranio::server
