#include "recording/recording.h"

#include <bit>
#include <cstring>

namespace cranio::recording {
namespace {

// The file is little-endian and written with plain copies of the values.
static_assert(std::endian::native == std::endian::little, "recordings assume a little-endian host");

// Block types. A reader skips types it does not know (forward compatibility).
enum BlockType : uint32_t {
  kWrench = 1,    // u64 count, then count × (6 × f64 wrench, u8 label)
  kAudio = 2,     // u64 count, then count × f32
  kCycle = 3,     // one CycleRecord, fields in declaration order, little-endian
  kEvent = 4,     // f64 time, u32 length, JSON {"type":…, "details":…}
  kEnd = 0xFFFF,  // u64 × 4 counts: wrench, audio, cycles, events
};

constexpr size_t kCycleBytes = 8 * (1 + 7 + 7 + 1 + 1 + 7) + 4 + 4;

template <typename T>
void put(std::string& buf, const T& v) {
  static_assert(std::is_trivially_copyable_v<T>);
  const char* p = reinterpret_cast<const char*>(&v);
  buf.append(p, sizeof v);
}

template <typename T>
T get(const char*& p, const char* end) {
  if (static_cast<size_t>(end - p) < sizeof(T))
    throw RecordingError("the file is truncated (a block ends early)");
  T v;
  std::memcpy(&v, p, sizeof v);
  p += sizeof v;
  return v;
}

std::string encode_cycle(const CycleRecord& c) {
  std::string b;
  b.reserve(kCycleBytes);
  put(b, c.time_s);
  for (double v : c.tcp_measured) put(b, v);
  for (double v : c.tcp_commanded) put(b, v);
  put(b, c.feed_mm_s);
  put(b, c.progress);
  for (double v : c.joints_rad) put(b, v);
  put(b, c.phase);
  put(b, c.state);
  return b;
}

}  // namespace

Writer::Writer(const std::filesystem::path& file, const nlohmann::json& metadata) : file_(file) {
  if (!metadata.is_object() || !metadata.contains("force_rate_hz") ||
      !metadata["force_rate_hz"].is_number() || !metadata.contains("audio_rate_hz") ||
      !metadata["audio_rate_hz"].is_number())
    throw RecordingError("recording metadata needs numbers force_rate_hz and audio_rate_hz");
  out_.open(file, std::ios::binary | std::ios::trunc);
  if (!out_) throw RecordingError("cannot write " + file.string());
  const std::string meta = metadata.dump();
  std::string head(kMagic, sizeof kMagic);
  put(head, kFormatVersion);
  put(head, static_cast<uint32_t>(meta.size()));
  head += meta;
  out_.write(head.data(), static_cast<std::streamsize>(head.size()));
}

Writer::~Writer() {
  if (!finished_) {
    try {
      finish();
    } catch (...) {
      // A destructor must not throw; an unfinished file is detected by the reader.
    }
  }
}

void Writer::block(uint32_t type, const void* payload, uint64_t size) {
  std::string head;
  put(head, type);
  put(head, static_cast<uint32_t>(0));
  put(head, size);
  out_.write(head.data(), static_cast<std::streamsize>(head.size()));
  out_.write(static_cast<const char*>(payload), static_cast<std::streamsize>(size));
  if (!out_) throw RecordingError("write failed: " + file_.string());
}

void Writer::wrench(const std::array<double, 6>* samples, size_t count, const uint8_t* labels) {
  if (count == 0) return;
  std::string b;
  b.reserve(8 + count * 49);
  put(b, static_cast<uint64_t>(count));
  for (size_t i = 0; i < count; ++i) {
    for (double v : samples[i]) put(b, v);
    put(b, labels ? labels[i] : static_cast<uint8_t>(0));
  }
  block(kWrench, b.data(), b.size());
  wrench_count_ += count;
}

void Writer::audio(const float* samples, size_t count) {
  if (count == 0) return;
  std::string b;
  put(b, static_cast<uint64_t>(count));
  b.append(reinterpret_cast<const char*>(samples), count * sizeof(float));
  block(kAudio, b.data(), b.size());
  audio_count_ += count;
}

void Writer::cycle(const CycleRecord& record) {
  const std::string b = encode_cycle(record);
  block(kCycle, b.data(), b.size());
  ++cycle_count_;
}

void Writer::event(const Event& e) {
  const std::string text = nlohmann::json{{"type", e.type}, {"details", e.details}}.dump();
  std::string b;
  put(b, e.time_s);
  put(b, static_cast<uint32_t>(text.size()));
  b += text;
  block(kEvent, b.data(), b.size());
  ++event_count_;
}

void Writer::finish() {
  if (finished_) return;
  std::string b;
  for (uint64_t n : {wrench_count_, audio_count_, cycle_count_, event_count_}) put(b, n);
  block(kEnd, b.data(), b.size());
  out_.close();
  finished_ = true;
  if (!out_) throw RecordingError("closing failed: " + file_.string());
}

void write(const std::filesystem::path& file, const Recording& r) {
  if (r.labels.size() != r.wrench.size())
    throw RecordingError("labels must have one entry per wrench sample");
  Writer w(file, r.metadata);
  w.wrench(r.wrench.data(), r.wrench.size(), r.labels.data());
  w.audio(r.audio.data(), r.audio.size());
  for (const auto& c : r.cycles) w.cycle(c);
  for (const auto& e : r.events) w.event(e);
  w.finish();
}

Recording read(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw RecordingError("cannot read " + file.string());
  const std::string data((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const char* p = data.data();
  const char* end = p + data.size();
  if (data.size() < 16 || std::memcmp(p, kMagic, sizeof kMagic) != 0)
    throw RecordingError(file.string() + " is not a Cranio recording (bad magic)");
  p += sizeof kMagic;
  const auto version = get<uint32_t>(p, end);
  if (version != kFormatVersion)
    throw RecordingError("recording format version " + std::to_string(version) +
                         " is not supported (this build reads " + std::to_string(kFormatVersion) +
                         ")");
  const auto meta_size = get<uint32_t>(p, end);
  if (static_cast<size_t>(end - p) < meta_size) throw RecordingError("metadata is truncated");
  Recording r;
  r.metadata = nlohmann::json::parse(std::string(p, meta_size), nullptr, false);
  if (r.metadata.is_discarded()) throw RecordingError("metadata is not valid JSON");
  p += meta_size;
  bool ended = false;
  while (p < end) {
    const auto type = get<uint32_t>(p, end);
    get<uint32_t>(p, end);
    const auto size = get<uint64_t>(p, end);
    if (static_cast<uint64_t>(end - p) < size)
      throw RecordingError("block of type " + std::to_string(type) + " is truncated");
    const char* q = p;
    const char* qend = p + size;
    switch (type) {
      case kWrench: {
        const auto n = get<uint64_t>(q, qend);
        if (n * 49 != size - 8) throw RecordingError("wrench block size does not match its count");
        for (uint64_t i = 0; i < n; ++i) {
          std::array<double, 6> w;
          for (double& v : w) v = get<double>(q, qend);
          r.wrench.push_back(w);
          r.labels.push_back(get<uint8_t>(q, qend));
        }
        break;
      }
      case kAudio: {
        const auto n = get<uint64_t>(q, qend);
        if (n * 4 != size - 8) throw RecordingError("audio block size does not match its count");
        const size_t at = r.audio.size();
        r.audio.resize(at + n);
        std::memcpy(r.audio.data() + at, q, n * 4);
        break;
      }
      case kCycle: {
        if (size != kCycleBytes) throw RecordingError("cycle block has the wrong size");
        CycleRecord c;
        c.time_s = get<double>(q, qend);
        for (double& v : c.tcp_measured) v = get<double>(q, qend);
        for (double& v : c.tcp_commanded) v = get<double>(q, qend);
        c.feed_mm_s = get<double>(q, qend);
        c.progress = get<double>(q, qend);
        for (double& v : c.joints_rad) v = get<double>(q, qend);
        c.phase = get<int32_t>(q, qend);
        c.state = get<int32_t>(q, qend);
        r.cycles.push_back(c);
        break;
      }
      case kEvent: {
        Event e;
        e.time_s = get<double>(q, qend);
        const auto n = get<uint32_t>(q, qend);
        if (static_cast<size_t>(qend - q) < n) throw RecordingError("event block is truncated");
        const auto j = nlohmann::json::parse(std::string(q, n), nullptr, false);
        if (j.is_discarded()) throw RecordingError("event is not valid JSON");
        e.type = j.value("type", "");
        e.details = j.value("details", nlohmann::json::object());
        r.events.push_back(std::move(e));
        break;
      }
      case kEnd: {
        const uint64_t counts[4] = {get<uint64_t>(q, qend), get<uint64_t>(q, qend),
                                    get<uint64_t>(q, qend), get<uint64_t>(q, qend)};
        if (counts[0] != r.wrench.size() || counts[1] != r.audio.size() ||
            counts[2] != r.cycles.size() || counts[3] != r.events.size())
          throw RecordingError("end block counts do not match the blocks read");
        ended = true;
        break;
      }
      default:
        break;  // a newer writer's block: skip
    }
    p += size;
    if (ended) break;
  }
  if (!ended) throw RecordingError(file.string() + " has no end block: the recording was cut off");
  return r;
}

}  // namespace cranio::recording
