// The perception model file (.cpm): metadata JSON (network and feature configuration,
// normalisation, class names, ABF defaults, training record) and named float tensors.
// Written by cranio-train (libtorch), read by the inference engine and the plugin, which do
// not link libtorch. Layout: docs/perception.md.
#pragma once

#include <cstdint>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <vector>

namespace cranio::perception {

inline constexpr uint32_t kModelFormatVersion = 1;

class ModelFileError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct Tensor {
  std::vector<int64_t> shape;
  std::vector<float> data;  // row-major, as libtorch stores a contiguous tensor
  int64_t numel() const;
};

struct ModelFile {
  nlohmann::json meta = nlohmann::json::object();
  std::map<std::string, Tensor> tensors;

  // Throws ModelFileError naming the tensor when it is missing or has another shape.
  const Tensor& get(const std::string& name, const std::vector<int64_t>& shape) const;
};

void write_model(const std::filesystem::path& path, const ModelFile& model);
ModelFile read_model(const std::filesystem::path& path);  // throws ModelFileError

}  // namespace cranio::perception
