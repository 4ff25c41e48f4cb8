/*
 * Cranio plugin ABI — the whole contract between craniod (the host) and a plugin .so.
 *
 * Rules (see docs/plugins.md for the long form):
 *  - Plain C only: fixed-width integers, doubles, pointers + lengths, 32-bit enums.
 *    Nothing from the C++ standard library crosses this boundary, and no exception may unwind
 *    through it (api/cranio/plugin.hpp catches them for C++ authors).
 *  - Every .so exports exactly one entry symbol, CRANIO_PLUGIN_ENTRY_NAME, returning a pointer
 *    to a descriptor that lives as long as the library is loaded.
 *  - Versioning: the host accepts a plugin whose abi_major equals the host's and whose
 *    abi_minor is <= the host's. Minor versions only ever append fields at the end of a
 *    struct (each struct carries its own struct_size) or add new functions at the end of a
 *    table; nothing is changed or reordered within a major version.
 *  - Ownership: whoever allocates frees. Buffers the host passes in are owned by the host and
 *    valid only during the call. A CranioBuffer a plugin fills is released by the host with
 *    the plugin's own free_buffer.
 *  - Errors are values: every call returns a CranioStatus and may write a NUL-terminated
 *    human-readable message into the caller's CranioError.
 *  - Units: millimetres, seconds, newtons, radians. Quaternions are (w, x, y, z), Hamilton.
 *    A pose named T_a_b maps coordinates in frame b to frame a.
 *  - Functions marked [control path] are called from the 100 Hz control thread: after the
 *    first call they must not allocate on the heap, take a lock another thread may hold,
 *    sleep, or do I/O other than to their own device. Each has a time budget the host
 *    enforces (docs/plugins.md): a call that overruns it ends the session in a fault.
 *  - Since 1.1 a table may end with functions a 1.0 plugin does not have: the host calls one
 *    only if the table's struct_size covers it and the pointer is not NULL.
 */
#ifndef CRANIO_PLUGIN_H_
#define CRANIO_PLUGIN_H_

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define CRANIO_ABI_VERSION_MAJOR 1
#define CRANIO_ABI_VERSION_MINOR 5

/* The one symbol every plugin exports. Type: CranioPluginEntryFn. */
#define CRANIO_PLUGIN_ENTRY_NAME "cranio_plugin_entry"

#if defined(__GNUC__)
#define CRANIO_PLUGIN_EXPORT __attribute__((visibility("default")))
#else
#define CRANIO_PLUGIN_EXPORT
#endif

/* ------------------------------------------------------------------------------------------ */
/* Status and errors                                                                          */
/* ------------------------------------------------------------------------------------------ */

typedef enum CranioStatus {
  CRANIO_OK = 0,
  CRANIO_ERROR_INVALID_ARGUMENT = 1, /* bad config or input; the message names the field */
  CRANIO_ERROR_UNSUPPORTED = 2,      /* the plugin does not offer this */
  CRANIO_ERROR_NOT_READY = 3,        /* called in the wrong state (e.g. step before load) */
  CRANIO_ERROR_BUFFER_TOO_SMALL = 4, /* caller's buffer was too small; size hint in message */
  CRANIO_ERROR_HARDWARE = 5,         /* device fault; the caller must go to a safe state */
  CRANIO_ERROR_TIMEOUT = 6,
  CRANIO_ERROR_INTERNAL = 7, /* a bug or an exception caught at the boundary */
  CRANIO_ERROR_OUT_OF_MEMORY = 8,
  CRANIO_STATUS_INTERNAL_ = 0x7fffffff /* keeps the enum 32-bit */
} CranioStatus;

#define CRANIO_ERROR_MESSAGE_CAPACITY 512

/* Caller-owned; a plugin writes a NUL-terminated message on failure. No allocation needed. */
typedef struct CranioError {
  char message[CRANIO_ERROR_MESSAGE_CAPACITY];
} CranioError;

/* A byte buffer allocated by the plugin and released by the host with the descriptor's
 * free_buffer. Used for JSON results whose size the host cannot know in advance. */
typedef struct CranioBuffer {
  char* data;
  size_t size;
} CranioBuffer;

/* ------------------------------------------------------------------------------------------ */
/* Host services handed to a plugin                                                           */
/* ------------------------------------------------------------------------------------------ */

typedef enum CranioLogLevel {
  CRANIO_LOG_DEBUG = 0,
  CRANIO_LOG_INFO = 1,
  CRANIO_LOG_WARN = 2,
  CRANIO_LOG_ERROR = 3,
  CRANIO_LOG_LEVEL_INTERNAL_ = 0x7fffffff
} CranioLogLevel;

typedef struct CranioHost {
  uint32_t struct_size;
  uint16_t abi_major;
  uint16_t abi_minor;
  void* context; /* pass back to the callbacks below */
  /* Thread-safe. Not for the control path: it may take a lock. */
  void (*log)(void* context, CranioLogLevel level, const char* plugin_name, const char* message);
  /* Folder the plugin may read data files from (models, calibration), NUL-terminated. */
  const char* data_dir;
} CranioHost;

/* ------------------------------------------------------------------------------------------ */
/* Shared plain-data types                                                                    */
/* ------------------------------------------------------------------------------------------ */

typedef enum CranioPluginKind {
  CRANIO_KIND_PLANNER = 1,
  CRANIO_KIND_PERCEPTION = 2,
  CRANIO_KIND_EXECUTOR = 3,
  CRANIO_KIND_HARDWARE = 4,
  CRANIO_KIND_INTERNAL_ = 0x7fffffff
} CranioPluginKind;

/* A rigid pose: position in mm and unit quaternion (w, x, y, z). */
typedef struct CranioPose {
  double position_mm[3];
  double quaternion_wxyz[4];
} CranioPose;

/* Bone-layer states, in the paper's order. */
typedef enum CranioBoneState {
  CRANIO_STATE_AIR = 0,
  CRANIO_STATE_OUTER_CORTICAL = 1,
  CRANIO_STATE_CANCELLOUS = 2,
  CRANIO_STATE_INNER_CORTICAL = 3,
  CRANIO_STATE_BREAKTHROUGH = 4,
  CRANIO_STATE_INTERNAL_ = 0x7fffffff
} CranioBoneState;

#define CRANIO_NUM_STATES 5
#define CRANIO_NUM_JOINTS 7

/* A triangle mesh in the model frame, mm. Host-owned for the duration of a call. */
typedef struct CranioMesh {
  const double* vertices_mm; /* 3 * vertex_count */
  uint64_t vertex_count;
  const uint32_t* triangles; /* 3 * triangle_count vertex indices */
  uint64_t triangle_count;
} CranioMesh;

/* One waypoint of a planned trajectory (tool-tip point, model or base frame as named). */
typedef struct CranioWaypoint {
  CranioPose pose;
  double phi_rad;  /* spiral angle */
  double alpha;    /* outer→inner blend, eq. (2) */
  double progress; /* ξ in [0, 1] along its trajectory */
  int32_t turn;
  /* Since 1.5 (was reserved, 0): how far the planner raised this point along n̂ to keep the
   * ball above the planned inner surface, µm (0 from an older planner, or not raised). */
  int32_t clearance_um;
} CranioWaypoint;

typedef struct CranioTrajectory {
  const CranioWaypoint* waypoints;
  uint64_t count;
} CranioTrajectory;

/* ------------------------------------------------------------------------------------------ */
/* Kind: planner                                                                              */
/* ------------------------------------------------------------------------------------------ */

typedef struct CranioPlannerApi {
  uint32_t struct_size;
  /* Plans on `mesh` (model frame) from a JSON request; fills `result_json` (plugin-allocated,
   * released with free_buffer). On CRANIO_ERROR_INVALID_ARGUMENT the plugin may also fill
   * `result_json` with a JSON object of error details (field, range) for the caller. */
  CranioStatus (*plan)(void* instance, const CranioMesh* mesh, const char* request_json,
                       size_t request_size, CranioBuffer* result_json, CranioError* error);
} CranioPlannerApi;

/* ------------------------------------------------------------------------------------------ */
/* Kind: perception                                                                           */
/* ------------------------------------------------------------------------------------------ */

/* The samples that arrived during one control cycle. Host-owned. */
typedef struct CranioSensorFrame {
  uint32_t struct_size;
  uint32_t reserved;
  double time_s;
  const double* wrench;  /* 6 * wrench_count: Fx Fy Fz [N] Tx Ty Tz [N·mm], tcp frame */
  uint64_t wrench_count; /* samples this cycle */
  double wrench_rate_hz;
  const float* audio; /* audio_count mono samples, full scale ±1 */
  uint64_t audio_count;
  double audio_rate_hz;
  double progress;       /* ξ along T_main, the progress prior */
  CranioPose T_base_tcp; /* measured TCP pose */
} CranioSensorFrame;

typedef struct CranioPerceptionOutput {
  uint32_t struct_size;
  CranioBoneState state;                   /* ABF estimate s_t */
  double raw_posterior[CRANIO_NUM_STATES]; /* network output O_t */
  double belief[CRANIO_NUM_STATES];        /* ABF belief b_t */
  int32_t locked;                          /* breakthrough lock engaged */
  int32_t reserved;
} CranioPerceptionOutput;

typedef struct CranioPerceptionApi {
  uint32_t struct_size;
  /* Clears all temporal state (start of a new run). */
  CranioStatus (*reset)(void* instance, CranioError* error);
  /* [control path] One 10 ms cycle. */
  CranioStatus (*step)(void* instance, const CranioSensorFrame* frame,
                       CranioPerceptionOutput* output, CranioError* error);
  /* Since 1.2, may be NULL (check struct_size). [control path] The executor refused the
   * breakthrough lock (declared before the bone could be cut through: its gate was closed):
   * release the lock and go on from a layer above the inner table, keeping the temporal
   * context of the signals (not a reset), so that a new lock needs fresh evidence — and a real
   * breakthrough must still be found after it: a perception that cannot promise that leaves
   * this NULL (it keeps its lock). Called between two step()s, at most once a cycle. */
  CranioStatus (*rearm)(void* instance, CranioError* error);
} CranioPerceptionApi;

/* ------------------------------------------------------------------------------------------ */
/* The cell context (since 1.1)                                                               */
/* ------------------------------------------------------------------------------------------ */

/* What kind of model a session was planned on. */
typedef enum CranioModelKind {
  CRANIO_MODEL_MESH = 1,    /* a surface mesh: outer surface, or outer and inner */
  CRANIO_MODEL_CT = 2,      /* a CT volume (its bone surface is the mesh) */
  CRANIO_MODEL_PHANTOM = 3, /* the built-in parametric phantom (its parameters in model_json) */
  CRANIO_MODEL_KIND_INTERNAL_ = 0x7fffffff
} CranioModelKind;

/* A scalar volume in the model frame. Voxel (i, j, k) sits at
 * origin_mm + direction · (i·spacing[0], j·spacing[1], k·spacing[2]). */
typedef struct CranioVolume {
  const float* values; /* x fastest: values[i + dims[0] * (j + dims[1] * k)], HU for a CT */
  int32_t dims[3];
  int32_t reserved;
  double origin_mm[3];
  double spacing_mm[3];
  double direction[9]; /* row-major 3x3; column c is index axis c in the model frame */
} CranioVolume;

/* The plugin-neutral description of what a session works on, handed by the host to the
 * hardware plugin before start(): the model the plan was made on and the planned window. A
 * simulator builds its ground truth from it; a real robot may ignore it. Host-owned and valid
 * only during the call: copy what you keep. */
typedef struct CranioCellContext {
  uint32_t struct_size;
  CranioModelKind model_kind;
  int64_t model_id;
  const char* model_name;     /* NUL-terminated */
  const char* model_json;     /* the model's stored metadata, a JSON object, NUL-terminated */
  const CranioMesh* surface;  /* the model's surface(s), model frame, mm; never NULL */
  const CranioVolume* volume; /* CT models: the volume; otherwise NULL */
  double window_center_mm[3]; /* the plan's o, model frame */
  double window_axis[3];      /* the plan's n̂, unit, pointing out of the skull, model frame */
  double window_radius_mm;    /* the plan's R */
  CranioPose first_tool_pose; /* T_main's first waypoint (tool tip and frame), model frame */
  double T_base_model[16];    /* where the host believes the model is (the registration, or a
                                 typed pose), row-major; the identity when it has neither yet
                                 (a simulator then reports its true pose in describe) */
  const char* robot_urdf;     /* the cell's robot description (URDF text), NUL-terminated */
} CranioCellContext;

/* ------------------------------------------------------------------------------------------ */
/* Kind: hardware (robot + sensors)                                                           */
/* ------------------------------------------------------------------------------------------ */

typedef struct CranioHardwareCommand {
  uint32_t struct_size;
  int32_t active;        /* 0: hold position (no new target) */
  CranioPose T_base_tcp; /* Cartesian target of the tool tip for this cycle */
  double feed_mm_s;      /* commanded tool-tip speed */
  double spindle_rpm;    /* 0 stops the spindle */
} CranioHardwareCommand;

/* Filled by the plugin into host-owned arrays of the stated capacity. */
typedef struct CranioHardwareFeedback {
  uint32_t struct_size;
  int32_t healthy;   /* 0: the device reports a fault (see error message) */
  double time_s;     /* device time of this feedback */
  uint64_t sequence; /* increases by one per fresh feedback; equal means stale */
  double joint_position_rad[CRANIO_NUM_JOINTS];
  CranioPose T_base_tcp; /* measured */
  double* wrench;        /* host buffer: 6 * wrench_capacity */
  uint64_t wrench_capacity;
  uint64_t wrench_count; /* written by the plugin */
  double wrench_rate_hz;
  float* audio; /* host buffer */
  uint64_t audio_capacity;
  uint64_t audio_count; /* written by the plugin */
  double audio_rate_hz;
} CranioHardwareFeedback;

typedef struct CranioHardwareApi {
  uint32_t struct_size;
  /* Connects and starts streaming. Not control path. */
  CranioStatus (*start)(void* instance, CranioError* error);
  /* [control path] One cycle: send `command`, collect feedback since the previous cycle. */
  CranioStatus (*cycle)(void* instance, const CranioHardwareCommand* command,
                        CranioHardwareFeedback* feedback, CranioError* error);
  /* [control path] Stop motion now and hold; must be safe to call in any state, repeatedly,
   * and from any thread, also while another thread is inside start() or cycle() (the host's
   * watchdog and e-stop call it when the control thread is stuck or not running). */
  CranioStatus (*safe_stop)(void* instance, CranioError* error);
  /* Disconnects. Not control path. */
  CranioStatus (*stop)(void* instance, CranioError* error);
  /* Optional (may be NULL): JSON report of ground truth (simulators only). */
  CranioStatus (*truth)(void* instance, CranioBuffer* report_json, CranioError* error);
  /* Since 1.1, may be NULL: the session's cell context, before start(). Not control path. A
   * plugin that cannot work on this model refuses with INVALID_ARGUMENT. Since 1.3 the host
   * may call it a second time, after describe, with the same model and window and only
   * first_tool_pose turned about the tool axis (it turns a round burr for the arm's joint
   * margins): keep the truth already built and take the new pose. A 1.1/1.2 plugin is called
   * once and its sessions keep the plan's turn. */
  CranioStatus (*set_cell)(void* instance, const CranioCellContext* cell, CranioError* error);
  /* Since 1.1, may be NULL: a JSON object about this device, after set_cell and before start():
   *   "simulated": true for a simulator (only a simulator may run faster than real time or
   *                without a registration; absent or false: real hardware);
   *   "T_base_model_true": row-major 4x4, a simulator's true model pose (used, with a
   *                warning, when a simulated session has no registration);
   *   "T_flange_tcp": row-major 4x4, the tool on the flange (tool axis = TCP y), for the host's
   *                joint-margin check; absent: a 150 mm straight spindle is assumed. */
  CranioStatus (*describe)(void* instance, CranioBuffer* info_json, CranioError* error);
} CranioHardwareApi;

/* ------------------------------------------------------------------------------------------ */
/* Kind: executor (closed-loop strategy)                                                      */
/* ------------------------------------------------------------------------------------------ */

typedef struct CranioExecutorInput {
  uint32_t struct_size;
  uint32_t reserved;
  double time_s;
  double dt_s;
  CranioPose T_base_tcp;                    /* measured */
  const CranioPerceptionOutput* perception; /* NULL when the strategy runs without perception */
  /* Since 1.1 (check struct_size): this cycle's mean |F| over its F/T samples (N) and the
   * RMS of its audio samples (full scale ±1), valid when `sensed` is non-zero. */
  double force_n;
  double sound_rms;
  int32_t sensed;
  int32_t reserved2;
  /* Since 1.4 (check struct_size): this cycle's amplitudes (full scale) of the spindle's
   * resonance harmonic, where a thin plate of bone under the cutter rings, and of the harmonic
   * below it (the load's reference), valid when `ring_sensed` is non-zero
   * (docs/execution.md, completion by sensing). */
  double ring_amplitude;
  double ring_reference_amplitude;
  int32_t ring_sensed;
  int32_t reserved3;
} CranioExecutorInput;

typedef enum CranioExecutorPhase {
  CRANIO_PHASE_IDLE = 0,
  CRANIO_PHASE_MAIN = 1,     /* following T_main */
  CRANIO_PHASE_RESIDUAL = 2, /* following T_aux or T_mod */
  CRANIO_PHASE_RETRACT = 3,
  CRANIO_PHASE_DONE = 4,
  CRANIO_PHASE_INTERNAL_ = 0x7fffffff
} CranioExecutorPhase;

typedef struct CranioExecutorOutput {
  uint32_t struct_size;
  CranioExecutorPhase phase;
  CranioPose T_base_tcp_target;
  double feed_mm_s;
  double progress;      /* ξ along T_main */
  int32_t breakthrough; /* latched */
  int32_t reserved;
  double delta_mm[3]; /* δ of eq. (6), base frame, valid once breakthrough is latched */
  /* Since 1.1 (check struct_size): completion by sensing (docs/execution.md). */
  int32_t pass;        /* the loop after T_main (0 during T_main) */
  int32_t contact;     /* bone heard this cycle */
  int32_t sensed_free; /* a whole loop heard no bone: the flap is free */
  int32_t reserved2;
  double arc_offset_max_mm; /* the deepest arc below T_mod (or T_aux) */
  /* Since 1.2 (check struct_size): non-zero asks the host to re-arm perception before the
   * next cycle (CranioPerceptionApi.rearm): its breakthrough was refused by the gate. */
  int32_t rearm_perception;
  int32_t refused_calls; /* breakthrough calls refused so far this run */
} CranioExecutorOutput;

/* Since 1.1: bounds the host's monitors need from an executor, valid after load(). */
typedef struct CranioExecutorLimits {
  uint32_t struct_size;
  uint32_t reserved;
  /* The deepest any target of this run may go below T_aux along n̂ (search and completion
   * passes), mm, >= 0. The host's depth guard sits this far (plus a margin) below T_aux. */
  double max_depth_below_aux_mm;
  double max_feed_mm_s; /* the fastest feed it commands */
} CranioExecutorLimits;

typedef struct CranioExecutorApi {
  uint32_t struct_size;
  /* Loads trajectories (model frame), T_base_model (row-major 4x4, mm) and JSON parameters
   * (v_set, v_safe, ξ_safe, …). Copies what it needs. Not control path. */
  CranioStatus (*load)(void* instance, const CranioTrajectory* main_path,
                       const CranioTrajectory* aux_path, const double T_base_model[16],
                       const char* params_json, size_t params_size, CranioError* error);
  /* [control path] One cycle. */
  CranioStatus (*step)(void* instance, const CranioExecutorInput* input,
                       CranioExecutorOutput* output, CranioError* error);
  /* Since 1.1, may be NULL (the host then allows no depth below T_aux): after load(). */
  CranioStatus (*limits)(void* instance, CranioExecutorLimits* limits, CranioError* error);
} CranioExecutorApi;

/* ------------------------------------------------------------------------------------------ */
/* The descriptor                                                                             */
/* ------------------------------------------------------------------------------------------ */

typedef struct CranioPluginDescriptor {
  uint32_t struct_size; /* sizeof(CranioPluginDescriptor) as the plugin was built */
  uint16_t abi_major;
  uint16_t abi_minor;
  CranioPluginKind kind;
  uint32_t reserved;
  const char* name;        /* unique across loaded plugins: [a-z0-9_.-]{1,64} */
  const char* version;     /* the plugin's own version, e.g. "1.2.0" */
  const char* description; /* one line for humans */

  /* Once after dlopen, before anything else. May be NULL. A failure refuses the plugin. */
  CranioStatus (*init)(const CranioHost* host, CranioError* error);
  /* Once before dlclose. May be NULL. */
  void (*shutdown)(void);

  /* Instances: `config_json` (may be empty) configures one instance. */
  CranioStatus (*create)(const char* config_json, size_t config_size, void** instance,
                         CranioError* error);
  void (*destroy)(void* instance);

  /* Releases a CranioBuffer's data the plugin allocated. */
  void (*free_buffer)(char* data);

  /* Kind-specific table: CranioPlannerApi, CranioPerceptionApi, CranioHardwareApi or
   * CranioExecutorApi, chosen by `kind`. Its first field is its struct_size. */
  const void* api;
} CranioPluginDescriptor;

typedef const CranioPluginDescriptor* (*CranioPluginEntryFn)(void);

#ifdef __cplusplus
} /* extern "C" */
#endif

#endif /* CRANIO_PLUGIN_H_ */
