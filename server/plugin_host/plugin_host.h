// Loads plugin .so files with dlopen(RTLD_NOW | RTLD_LOCAL) and checks each against the ABI
// contract in api/cranio/plugin.h. A plugin that fails any check is refused with a reason
// (and logged); it never stops the host. See docs/plugins.md for the rules checked.
#pragma once

#include <filesystem>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "cranio/plugin.h"

namespace cranio::plugins {

std::string_view kind_name(CranioPluginKind kind);
std::optional<CranioPluginKind> parse_kind(std::string_view name);
std::string_view status_name(CranioStatus status);

struct LoadedPlugin {
  std::string name;
  std::string version;
  std::string description;
  std::filesystem::path path;
  CranioPluginKind kind;
  uint16_t abi_major;
  uint16_t abi_minor;
  const CranioPluginDescriptor* descriptor;
  void* handle;  // from dlopen
};

struct RefusedPlugin {
  std::filesystem::path path;
  std::string name;    // empty when the descriptor could not be read
  std::string code;    // machine-readable: "abi_major_mismatch", "missing_entry_symbol", …
  std::string reason;  // for humans
};

// Thrown by PluginInstance when a plugin call fails; carries the plugin's status and message.
class PluginError : public std::runtime_error {
 public:
  PluginError(CranioStatus status, const std::string& message)
      : std::runtime_error(message), status_(status) {}
  CranioStatus status() const { return status_; }

 private:
  CranioStatus status_;
};

class PluginHost {
 public:
  // `data_dir` is handed to plugins through CranioHost.
  explicit PluginHost(std::filesystem::path data_dir);
  ~PluginHost();
  PluginHost(const PluginHost&) = delete;
  PluginHost& operator=(const PluginHost&) = delete;

  // Loads every *.so in `folder` (not recursive), in name order. A missing folder is
  // recorded as a refusal of that path.
  void load_folder(const std::filesystem::path& folder);
  // Returns true if loaded.
  bool load_file(const std::filesystem::path& file);

  const std::vector<LoadedPlugin>& loaded() const { return loaded_; }
  const std::vector<RefusedPlugin>& refused() const { return refused_; }
  const LoadedPlugin* find(std::string_view name) const;
  std::vector<const LoadedPlugin*> of_kind(CranioPluginKind kind) const;
  size_t count(CranioPluginKind kind) const;

  nlohmann::json to_json() const;
  const CranioHost& host_api() const { return host_api_; }

 private:
  void refuse(const std::filesystem::path& path, std::string name, std::string code,
              std::string reason);

  std::string data_dir_;
  CranioHost host_api_;
  std::vector<LoadedPlugin> loaded_;
  std::vector<RefusedPlugin> refused_;
};

// One plugin instance (create/destroy), RAII.
class PluginInstance {
 public:
  PluginInstance(const LoadedPlugin& plugin, std::string_view config_json);
  ~PluginInstance();
  PluginInstance(const PluginInstance&) = delete;
  PluginInstance& operator=(const PluginInstance&) = delete;

  void* get() const { return instance_; }
  const LoadedPlugin& plugin() const { return plugin_; }
  // Kind-specific table, or nullptr if the plugin is of another kind.
  const CranioPlannerApi* planner() const;
  const CranioPerceptionApi* perception() const;
  const CranioHardwareApi* hardware() const;
  const CranioExecutorApi* executor() const;

  // Takes ownership of a plugin-filled buffer and returns its bytes.
  std::string take(CranioBuffer& buffer) const;

 private:
  const LoadedPlugin& plugin_;
  void* instance_ = nullptr;
};

}  // namespace cranio::plugins
