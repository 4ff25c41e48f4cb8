#include "plugin_host/plugin_host.h"

#include <dlfcn.h>

#include <algorithm>
#include <cstddef>
#include <cstring>

#include "log.h"

namespace cranio::plugins {
namespace fs = std::filesystem;

namespace {

// The smallest struct sizes an ABI 1.0 plugin may report: every field of 1.0 present.
constexpr size_t kDescriptorSizeV1_0 = offsetof(CranioPluginDescriptor, api) + sizeof(void*);
constexpr size_t kPlannerApiSizeV1_0 = offsetof(CranioPlannerApi, plan) + sizeof(void*);
constexpr size_t kPerceptionApiSizeV1_0 = offsetof(CranioPerceptionApi, step) + sizeof(void*);
constexpr size_t kHardwareApiSizeV1_0 = offsetof(CranioHardwareApi, truth) + sizeof(void*);
constexpr size_t kExecutorApiSizeV1_0 = offsetof(CranioExecutorApi, step) + sizeof(void*);

void host_log(void* /*context*/, CranioLogLevel level, const char* plugin_name,
              const char* message) {
  nlohmann::json fields = {{"plugin", plugin_name ? plugin_name : "?"},
                           {"message", message ? message : ""}};
  switch (level) {
    case CRANIO_LOG_DEBUG:
      log::debug("plugin.log", fields);
      break;
    case CRANIO_LOG_WARN:
      log::warn("plugin.log", fields);
      break;
    case CRANIO_LOG_ERROR:
      log::error("plugin.log", fields);
      break;
    default:
      log::info("plugin.log", fields);
      break;
  }
}

bool valid_name(const char* name) {
  if (name == nullptr) return false;
  const size_t n = std::strlen(name);
  if (n == 0 || n > 64) return false;
  for (size_t i = 0; i < n; ++i) {
    const char c = name[i];
    if (!((c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_' || c == '-' || c == '.'))
      return false;
  }
  return true;
}

// Checks the kind-specific table; returns an empty string if good, else the reason.
std::string check_api(const CranioPluginDescriptor& d) {
  if (d.api == nullptr) return "api table is null";
  const uint32_t size = *static_cast<const uint32_t*>(d.api);
  auto need = [&](size_t minimum, const char* table) -> std::string {
    if (size < minimum)
      return std::string(table) + ".struct_size is " + std::to_string(size) +
             ", ABI 1.0 needs at least " + std::to_string(minimum);
    return "";
  };
  switch (d.kind) {
    case CRANIO_KIND_PLANNER: {
      if (auto r = need(kPlannerApiSizeV1_0, "CranioPlannerApi"); !r.empty()) return r;
      const auto* a = static_cast<const CranioPlannerApi*>(d.api);
      if (!a->plan) return "CranioPlannerApi.plan is null";
      return "";
    }
    case CRANIO_KIND_PERCEPTION: {
      if (auto r = need(kPerceptionApiSizeV1_0, "CranioPerceptionApi"); !r.empty()) return r;
      const auto* a = static_cast<const CranioPerceptionApi*>(d.api);
      if (!a->reset) return "CranioPerceptionApi.reset is null";
      if (!a->step) return "CranioPerceptionApi.step is null";
      return "";
    }
    case CRANIO_KIND_HARDWARE: {
      if (auto r = need(kHardwareApiSizeV1_0, "CranioHardwareApi"); !r.empty()) return r;
      const auto* a = static_cast<const CranioHardwareApi*>(d.api);
      if (!a->start) return "CranioHardwareApi.start is null";
      if (!a->cycle) return "CranioHardwareApi.cycle is null";
      if (!a->safe_stop) return "CranioHardwareApi.safe_stop is null";
      if (!a->stop) return "CranioHardwareApi.stop is null";
      return "";  // truth is optional
    }
    case CRANIO_KIND_EXECUTOR: {
      if (auto r = need(kExecutorApiSizeV1_0, "CranioExecutorApi"); !r.empty()) return r;
      const auto* a = static_cast<const CranioExecutorApi*>(d.api);
      if (!a->load) return "CranioExecutorApi.load is null";
      if (!a->step) return "CranioExecutorApi.step is null";
      return "";
    }
    default:
      return "unknown kind";
  }
}

}  // namespace

std::string_view kind_name(CranioPluginKind kind) {
  switch (kind) {
    case CRANIO_KIND_PLANNER:
      return "planner";
    case CRANIO_KIND_PERCEPTION:
      return "perception";
    case CRANIO_KIND_EXECUTOR:
      return "executor";
    case CRANIO_KIND_HARDWARE:
      return "hardware";
    default:
      return "unknown";
  }
}

std::optional<CranioPluginKind> parse_kind(std::string_view name) {
  for (auto k :
       {CRANIO_KIND_PLANNER, CRANIO_KIND_PERCEPTION, CRANIO_KIND_EXECUTOR, CRANIO_KIND_HARDWARE})
    if (kind_name(k) == name) return k;
  return std::nullopt;
}

std::string_view status_name(CranioStatus status) {
  switch (status) {
    case CRANIO_OK:
      return "ok";
    case CRANIO_ERROR_INVALID_ARGUMENT:
      return "invalid_argument";
    case CRANIO_ERROR_UNSUPPORTED:
      return "unsupported";
    case CRANIO_ERROR_NOT_READY:
      return "not_ready";
    case CRANIO_ERROR_BUFFER_TOO_SMALL:
      return "buffer_too_small";
    case CRANIO_ERROR_HARDWARE:
      return "hardware";
    case CRANIO_ERROR_TIMEOUT:
      return "timeout";
    case CRANIO_ERROR_INTERNAL:
      return "internal";
    case CRANIO_ERROR_OUT_OF_MEMORY:
      return "out_of_memory";
    default:
      return "unknown_status";
  }
}

PluginHost::PluginHost(fs::path data_dir) : data_dir_(data_dir.string()) {
  host_api_ =
      CranioHost{sizeof(CranioHost), CRANIO_ABI_VERSION_MAJOR, CRANIO_ABI_VERSION_MINOR, this,
                 &host_log,          data_dir_.c_str()};
}

PluginHost::~PluginHost() {
  for (auto it = loaded_.rbegin(); it != loaded_.rend(); ++it) {
    if (it->descriptor->shutdown) it->descriptor->shutdown();
    dlclose(it->handle);
  }
}

void PluginHost::refuse(const fs::path& path, std::string name, std::string code,
                        std::string reason) {
  log::warn("plugin.refused",
            {{"path", path.string()}, {"name", name}, {"code", code}, {"reason", reason}});
  refused_.push_back({path, std::move(name), std::move(code), std::move(reason)});
}

void PluginHost::load_folder(const fs::path& folder) {
  std::error_code ec;
  if (!fs::is_directory(folder, ec)) {
    refuse(folder, "", "missing_folder", "plugin folder does not exist or is not a folder");
    return;
  }
  std::vector<fs::path> files;
  for (const auto& entry : fs::directory_iterator(folder, ec))
    if (entry.is_regular_file() && entry.path().extension() == ".so") files.push_back(entry.path());
  std::sort(files.begin(), files.end());
  for (const auto& f : files) load_file(f);
}

bool PluginHost::load_file(const fs::path& file) {
  dlerror();
  void* handle = dlopen(file.c_str(), RTLD_NOW | RTLD_LOCAL);
  if (handle == nullptr) {
    const char* e = dlerror();
    refuse(file, "", "dlopen_failed", e ? e : "dlopen failed");
    return false;
  }
  auto reject = [&](std::string name, std::string code, std::string reason) {
    refuse(file, std::move(name), std::move(code), std::move(reason));
    dlclose(handle);
    return false;
  };
  dlerror();
  void* symbol = dlsym(handle, CRANIO_PLUGIN_ENTRY_NAME);
  if (symbol == nullptr)
    return reject("", "missing_entry_symbol",
                  std::string("no exported symbol '") + CRANIO_PLUGIN_ENTRY_NAME + "'");
  auto entry = reinterpret_cast<CranioPluginEntryFn>(symbol);
  const CranioPluginDescriptor* d = entry();
  if (d == nullptr) return reject("", "null_descriptor", "entry function returned NULL");
  // struct_size and the version fields come first, so they are readable in any layout.
  if (d->struct_size < offsetof(CranioPluginDescriptor, kind))
    return reject("", "short_descriptor",
                  "descriptor struct_size " + std::to_string(d->struct_size) +
                      " is too small to hold a version");
  const std::string abi = std::to_string(d->abi_major) + "." + std::to_string(d->abi_minor);
  const std::string host_abi =
      std::to_string(CRANIO_ABI_VERSION_MAJOR) + "." + std::to_string(CRANIO_ABI_VERSION_MINOR);
  if (d->abi_major != CRANIO_ABI_VERSION_MAJOR)
    return reject(
        "", "abi_major_mismatch",
        "plugin ABI " + abi + " has a different major version than the host's " + host_abi);
  if (d->abi_minor > CRANIO_ABI_VERSION_MINOR)
    return reject(
        "", "abi_minor_newer",
        "plugin ABI " + abi + " is newer than the host's " + host_abi + "; upgrade craniod");
  if (d->struct_size < kDescriptorSizeV1_0)
    return reject("", "short_descriptor",
                  "descriptor struct_size " + std::to_string(d->struct_size) +
                      " is smaller than ABI 1.0's " + std::to_string(kDescriptorSizeV1_0));
  if (!valid_name(d->name))
    return reject("", "bad_name", "plugin name must match [a-z0-9_.-]{1,64}");
  const std::string name = d->name;
  if (kind_name(d->kind) == "unknown")
    return reject(name, "unknown_kind",
                  "unknown plugin kind " + std::to_string(static_cast<uint32_t>(d->kind)));
  if (d->version == nullptr || d->version[0] == '\0')
    return reject(name, "missing_field", "descriptor.version is empty");
  if (!d->create || !d->destroy || !d->free_buffer)
    return reject(name, "missing_function",
                  "descriptor must provide create, destroy and free_buffer");
  if (auto why = check_api(*d); !why.empty()) return reject(name, "bad_api_table", why);
  if (find(name) != nullptr)
    return reject(
        name, "duplicate_name",
        "a plugin named '" + name + "' is already loaded from " + find(name)->path.string());
  if (d->init) {
    CranioError err{};
    const CranioStatus st = d->init(&host_api_, &err);
    if (st != CRANIO_OK) {
      err.message[CRANIO_ERROR_MESSAGE_CAPACITY - 1] = '\0';
      return reject(name, "init_failed",
                    "init returned " + std::string(status_name(st)) + ": " + err.message);
    }
  }
  loaded_.push_back({name, d->version, d->description ? d->description : "", file, d->kind,
                     d->abi_major, d->abi_minor, d, handle});
  log::info("plugin.loaded", {{"path", file.string()},
                              {"name", name},
                              {"kind", kind_name(d->kind)},
                              {"version", d->version},
                              {"abi", abi}});
  return true;
}

const LoadedPlugin* PluginHost::find(std::string_view name) const {
  for (const auto& p : loaded_)
    if (p.name == name) return &p;
  return nullptr;
}

std::vector<const LoadedPlugin*> PluginHost::of_kind(CranioPluginKind kind) const {
  std::vector<const LoadedPlugin*> out;
  for (const auto& p : loaded_)
    if (p.kind == kind) out.push_back(&p);
  return out;
}

size_t PluginHost::count(CranioPluginKind kind) const {
  return of_kind(kind).size();
}

nlohmann::json PluginHost::to_json() const {
  nlohmann::json loaded = nlohmann::json::array();
  for (const auto& p : loaded_)
    loaded.push_back({{"name", p.name},
                      {"kind", kind_name(p.kind)},
                      {"version", p.version},
                      {"description", p.description},
                      {"abi", std::to_string(p.abi_major) + "." + std::to_string(p.abi_minor)},
                      {"path", p.path.string()}});
  nlohmann::json refused = nlohmann::json::array();
  for (const auto& r : refused_)
    refused.push_back(
        {{"path", r.path.string()}, {"name", r.name}, {"code", r.code}, {"reason", r.reason}});
  return {{"host_abi", std::to_string(CRANIO_ABI_VERSION_MAJOR) + "." +
                           std::to_string(CRANIO_ABI_VERSION_MINOR)},
          {"loaded", loaded},
          {"refused", refused}};
}

PluginInstance::PluginInstance(const LoadedPlugin& plugin, std::string_view config_json)
    : plugin_(plugin) {
  CranioError err{};
  const CranioStatus st =
      plugin.descriptor->create(config_json.data(), config_json.size(), &instance_, &err);
  if (st != CRANIO_OK) {
    err.message[CRANIO_ERROR_MESSAGE_CAPACITY - 1] = '\0';
    throw PluginError(
        st, plugin.name + ": create failed (" + std::string(status_name(st)) + "): " + err.message);
  }
  if (instance_ == nullptr)
    throw PluginError(CRANIO_ERROR_INTERNAL, plugin.name + ": create returned no instance");
}

PluginInstance::~PluginInstance() {
  if (instance_ != nullptr) plugin_.descriptor->destroy(instance_);
}

const CranioPlannerApi* PluginInstance::planner() const {
  return plugin_.kind == CRANIO_KIND_PLANNER
             ? static_cast<const CranioPlannerApi*>(plugin_.descriptor->api)
             : nullptr;
}
const CranioPerceptionApi* PluginInstance::perception() const {
  return plugin_.kind == CRANIO_KIND_PERCEPTION
             ? static_cast<const CranioPerceptionApi*>(plugin_.descriptor->api)
             : nullptr;
}
const CranioHardwareApi* PluginInstance::hardware() const {
  return plugin_.kind == CRANIO_KIND_HARDWARE
             ? static_cast<const CranioHardwareApi*>(plugin_.descriptor->api)
             : nullptr;
}
const CranioExecutorApi* PluginInstance::executor() const {
  return plugin_.kind == CRANIO_KIND_EXECUTOR
             ? static_cast<const CranioExecutorApi*>(plugin_.descriptor->api)
             : nullptr;
}

std::string PluginInstance::take(CranioBuffer& buffer) const {
  std::string out;
  if (buffer.data != nullptr) {
    out.assign(buffer.data, buffer.size);
    plugin_.descriptor->free_buffer(buffer.data);
  }
  buffer = CranioBuffer{nullptr, 0};
  return out;
}

}  // namespace cranio::plugins
