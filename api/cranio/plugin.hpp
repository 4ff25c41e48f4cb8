// Header-only helpers for writing a Cranio plugin in C++.
//
// The C ABI (plugin.h) must never see an exception. Wrap every entry point's body in
// cranio::plugin::guard(), which turns exceptions into a CranioStatus plus message:
//
//   CranioStatus my_plan(void* self, const CranioMesh* m, const char* req, size_t n,
//                        CranioBuffer* out, CranioError* err) {
//     return cranio::plugin::guard(err, [&] {
//       auto& planner = *static_cast<MyPlanner*>(self);
//       cranio::plugin::fill_buffer(out, planner.plan(*m, {req, n}));
//     });
//   }
//
// Throw cranio::plugin::Error(CRANIO_ERROR_INVALID_ARGUMENT, "radius_mm must be > 0") for a
// specific status; std::invalid_argument maps to INVALID_ARGUMENT, std::bad_alloc to
// OUT_OF_MEMORY, anything else to INTERNAL.
#ifndef CRANIO_PLUGIN_HPP_
#define CRANIO_PLUGIN_HPP_

#include <cstdlib>
#include <cstring>
#include <exception>
#include <new>
#include <stdexcept>
#include <string>
#include <string_view>
#include <type_traits>

#include "cranio/plugin.h"

namespace cranio::plugin {

// An exception that carries the status to report across the boundary.
class Error : public std::runtime_error {
 public:
  Error(CranioStatus status, const std::string& message)
      : std::runtime_error(message), status_(status) {}
  CranioStatus status() const noexcept { return status_; }

 private:
  CranioStatus status_;
};

// Writes a truncated, always NUL-terminated message. Safe with a null `error`.
inline void set_error(CranioError* error, std::string_view message) noexcept {
  if (error == nullptr) return;
  const size_t n = message.size() < CRANIO_ERROR_MESSAGE_CAPACITY - 1
                       ? message.size()
                       : CRANIO_ERROR_MESSAGE_CAPACITY - 1;
  std::memcpy(error->message, message.data(), n);
  error->message[n] = '\0';
}

// Runs `body` and converts whatever it throws into a status. `body` returns void or a
// CranioStatus (for calls that report a non-exceptional failure).
template <typename Body>
CranioStatus guard(CranioError* error, Body&& body) noexcept {
  try {
    if constexpr (std::is_same_v<decltype(body()), CranioStatus>) {
      return body();
    } else {
      body();
      return CRANIO_OK;
    }
  } catch (const Error& e) {
    set_error(error, e.what());
    return e.status();
  } catch (const std::invalid_argument& e) {
    set_error(error, e.what());
    return CRANIO_ERROR_INVALID_ARGUMENT;
  } catch (const std::bad_alloc&) {
    set_error(error, "out of memory");
    return CRANIO_ERROR_OUT_OF_MEMORY;
  } catch (const std::exception& e) {
    set_error(error, e.what());
    return CRANIO_ERROR_INTERNAL;
  } catch (...) {
    set_error(error, "unknown exception caught at the plugin boundary");
    return CRANIO_ERROR_INTERNAL;
  }
}

// Buffers handed to the host are malloc'ed so that free_buffer below can release them.
inline void fill_buffer(CranioBuffer* out, std::string_view bytes) {
  if (out == nullptr) throw Error(CRANIO_ERROR_INVALID_ARGUMENT, "result buffer is null");
  char* data = static_cast<char*>(std::malloc(bytes.size() + 1));
  if (data == nullptr) throw std::bad_alloc();
  std::memcpy(data, bytes.data(), bytes.size());
  data[bytes.size()] = '\0';
  out->data = data;
  out->size = bytes.size();
}

// Use as the descriptor's free_buffer when buffers come from fill_buffer().
inline void free_buffer(char* data) noexcept {
  std::free(data);
}

// Trampolines for descriptor.create / destroy: T must be constructible from std::string_view
// (the JSON configuration, possibly empty).
template <typename T>
CranioStatus create_instance(const char* config_json, size_t config_size, void** instance,
                             CranioError* error) noexcept {
  return guard(error, [&] {
    if (instance == nullptr)
      throw Error(CRANIO_ERROR_INVALID_ARGUMENT, "instance out-param is null");
    const std::string_view config =
        config_json == nullptr ? std::string_view{} : std::string_view{config_json, config_size};
    *instance = new T(config);
  });
}

template <typename T>
void destroy_instance(void* instance) noexcept {
  delete static_cast<T*>(instance);
}

// The instance pointer cast, with a clear error instead of a crash on null.
template <typename T>
T& self(void* instance) {
  if (instance == nullptr) throw Error(CRANIO_ERROR_INVALID_ARGUMENT, "instance is null");
  return *static_cast<T*>(instance);
}

#if __cplusplus >= 202002L
// The C-ABI glue of a hardware plugin, for a class T with
//   void start();  CranioStatus cycle(const CranioHardwareCommand*, CranioHardwareFeedback*,
//   CranioError*);  void safe_stop();  void stop();
// and, optionally, std::string truth() const;  void set_cell(const CranioCellContext&);
// std::string describe() const. Every entry point is behind guard():
//
//   const CranioHardwareApi kApi = cranio::plugin::HardwareTrampolines<MyRobot>::api();
template <typename T>
struct HardwareTrampolines {
  static CranioStatus start(void* s, CranioError* e) noexcept {
    return guard(e, [&] { self<T>(s).start(); });
  }
  static CranioStatus cycle(void* s, const CranioHardwareCommand* c, CranioHardwareFeedback* f,
                            CranioError* e) noexcept {
    return guard(e, [&] { return self<T>(s).cycle(c, f, e); });
  }
  static CranioStatus safe_stop(void* s, CranioError* e) noexcept {
    return guard(e, [&] { self<T>(s).safe_stop(); });
  }
  static CranioStatus stop(void* s, CranioError* e) noexcept {
    return guard(e, [&] { self<T>(s).stop(); });
  }
  static CranioStatus truth(void* s, CranioBuffer* out, CranioError* e) noexcept {
    return guard(e, [&] { fill_buffer(out, self<T>(s).truth()); });
  }
  static CranioStatus set_cell(void* s, const CranioCellContext* cell, CranioError* e) noexcept {
    return guard(e, [&] {
      if (cell == nullptr || cell->struct_size < sizeof(CranioCellContext))
        throw Error(CRANIO_ERROR_INVALID_ARGUMENT, "cell context is null or too small");
      self<T>(s).set_cell(*cell);
    });
  }
  static CranioStatus describe(void* s, CranioBuffer* out, CranioError* e) noexcept {
    return guard(e, [&] { fill_buffer(out, self<T>(s).describe()); });
  }
  static constexpr CranioHardwareApi api() {
    CranioHardwareApi a{};
    a.struct_size = sizeof(CranioHardwareApi);
    a.start = start;
    a.cycle = cycle;
    a.safe_stop = safe_stop;
    a.stop = stop;
    if constexpr (requires(const T& t) { t.truth(); }) a.truth = truth;
    if constexpr (requires(T & t, const CranioCellContext& c) { t.set_cell(c); })
      a.set_cell = set_cell;
    if constexpr (requires(const T& t) { t.describe(); }) a.describe = describe;
    return a;
  }
};
// The C-ABI glue of a perception plugin, for a class T with
//   void reset();  CranioStatus step(const CranioSensorFrame*, CranioPerceptionOutput*,
//   CranioError*);
// and, optionally (ABI 1.2), void rearm() — only if T can release a refused breakthrough lock
// and still find a real breakthrough after it; without it the table's rearm is NULL and the
// lock stays. Every entry point is behind guard() (a try block costs nothing until something
// throws: on the control path an exception becomes a status the control loop trips on):
//
//   const CranioPerceptionApi kApi = cranio::plugin::PerceptionTrampolines<MyFilter>::api();
template <typename T>
struct PerceptionTrampolines {
  static CranioStatus reset(void* s, CranioError* e) noexcept {
    return guard(e, [&] { self<T>(s).reset(); });
  }
  static CranioStatus step(void* s, const CranioSensorFrame* f, CranioPerceptionOutput* out,
                           CranioError* e) noexcept {
    return guard(e, [&] { return self<T>(s).step(f, out, e); });
  }
  static CranioStatus rearm(void* s, CranioError* e) noexcept {
    return guard(e, [&] { self<T>(s).rearm(); });
  }
  static constexpr CranioPerceptionApi api() {
    CranioPerceptionApi a{};
    a.struct_size = sizeof(CranioPerceptionApi);
    a.reset = reset;
    a.step = step;
    if constexpr (requires(T & t) { t.rearm(); }) a.rearm = rearm;
    return a;
  }
};
#endif

}  // namespace cranio::plugin

#endif  // CRANIO_PLUGIN_HPP_
