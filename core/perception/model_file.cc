#include "perception/model_file.h"

#include <cstring>
#include <fstream>
#include <numeric>
#include <sstream>

namespace cranio::perception {
namespace {

constexpr char kMagic[8] = {'C', 'R', 'A', 'N', 'I', 'O', 'P', 'M'};

std::string shape_text(const std::vector<int64_t>& s) {
  std::string t = "[";
  for (size_t i = 0; i < s.size(); ++i) t += (i ? ", " : "") + std::to_string(s[i]);
  return t + "]";
}

template <typename T>
void put(std::ostream& out, T v) {
  out.write(reinterpret_cast<const char*>(&v),
            sizeof v);  // little-endian hosts only (x86-64, arm64)
}

}  // namespace

int64_t Tensor::numel() const {
  return std::accumulate(shape.begin(), shape.end(), int64_t{1}, std::multiplies<>());
}

const Tensor& ModelFile::get(const std::string& name, const std::vector<int64_t>& shape) const {
  const auto it = tensors.find(name);
  if (it == tensors.end()) throw ModelFileError("model has no tensor '" + name + "'");
  if (it->second.shape != shape)
    throw ModelFileError("tensor '" + name + "' has shape " + shape_text(it->second.shape) +
                         ", the network configuration needs " + shape_text(shape));
  return it->second;
}

void write_model(const std::filesystem::path& path, const ModelFile& model) {
  nlohmann::json meta = model.meta;
  meta["format"] = "cranio-perception-model";
  meta["format_version"] = kModelFormatVersion;
  meta["tensors"] = nlohmann::json::array();
  for (const auto& [name, t] : model.tensors) {
    if (t.numel() != static_cast<int64_t>(t.data.size()))
      throw ModelFileError("tensor '" + name + "' data does not match its shape");
    meta["tensors"].push_back({{"name", name}, {"shape", t.shape}});
  }
  const std::string text = meta.dump();
  const auto tmp = path.string() + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw ModelFileError("cannot write " + tmp);
    out.write(kMagic, sizeof kMagic);
    put<uint32_t>(out, kModelFormatVersion);
    put<uint32_t>(out, static_cast<uint32_t>(text.size()));
    out.write(text.data(), static_cast<std::streamsize>(text.size()));
    for (const auto& [name, t] : model.tensors)
      out.write(reinterpret_cast<const char*>(t.data.data()),
                static_cast<std::streamsize>(t.data.size() * sizeof(float)));
    out.flush();
    if (!out) throw ModelFileError("write failed: " + tmp);
  }
  std::filesystem::rename(tmp, path);  // a crash mid-write never leaves a half model in place
}

ModelFile read_model(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ModelFileError("cannot open model file " + path.string());
  char magic[8] = {};
  uint32_t version = 0, length = 0;
  in.read(magic, sizeof magic);
  if (!in || std::memcmp(magic, kMagic, sizeof magic) != 0)
    throw ModelFileError(path.string() + " is not a Cranio perception model (bad magic)");
  in.read(reinterpret_cast<char*>(&version), sizeof version);
  in.read(reinterpret_cast<char*>(&length), sizeof length);
  if (!in) throw ModelFileError(path.string() + ": truncated header");
  if (version != kModelFormatVersion)
    throw ModelFileError(path.string() + ": model format version " + std::to_string(version) +
                         ", this build reads version " + std::to_string(kModelFormatVersion));
  if (length > (64u << 20)) throw ModelFileError(path.string() + ": metadata too large");
  std::string text(length, '\0');
  in.read(text.data(), length);
  if (!in) throw ModelFileError(path.string() + ": truncated metadata");
  ModelFile m;
  try {
    m.meta = nlohmann::json::parse(text);
  } catch (const std::exception& e) {
    throw ModelFileError(path.string() + ": metadata is not JSON: " + e.what());
  }
  if (!m.meta.contains("tensors") || !m.meta["tensors"].is_array())
    throw ModelFileError(path.string() + ": metadata lists no tensors");
  for (const auto& entry : m.meta["tensors"]) {
    Tensor t;
    const std::string name = entry.value("name", "");
    try {
      t.shape = entry.at("shape").get<std::vector<int64_t>>();
    } catch (const std::exception&) {
      throw ModelFileError(path.string() + ": tensor '" + name + "' has no valid shape");
    }
    const int64_t n = t.numel();
    if (name.empty() || n < 0 || n > (int64_t{1} << 28))
      throw ModelFileError(path.string() + ": bad tensor entry '" + name + "'");
    t.data.resize(static_cast<size_t>(n));
    in.read(reinterpret_cast<char*>(t.data.data()), static_cast<std::streamsize>(n * 4));
    if (!in) throw ModelFileError(path.string() + ": truncated at tensor '" + name + "'");
    m.tensors.emplace(name, std::move(t));
  }
  if (in.peek() != std::char_traits<char>::eof())
    throw ModelFileError(path.string() + ": trailing bytes after the last tensor");
  return m;
}

}  // namespace cranio::perception
