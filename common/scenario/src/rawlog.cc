#include "ilot/scenario/rawlog.h"

#include <bit>
#include <cstring>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "ilot/util/hash.h"

namespace ilot::scenario {
namespace {

static_assert(std::endian::native == std::endian::little, "rawlog I/O assumes little-endian");

constexpr char kMagic[8] = {'I', 'L', 'O', 'T', 'R', 'A', 'W', '1'};
constexpr std::uint32_t kVersion = 1;
constexpr std::uint32_t kBundleTag = 0x4c444e42;  // "BNDL"
constexpr std::uint64_t kMaxString = 64ull << 20;
constexpr std::uint64_t kMaxPayload = 1ull << 30;

class Buf {
 public:
  template <typename T>
  void Put(const T& v) {
    const auto* p = reinterpret_cast<const char*>(&v);
    bytes_.insert(bytes_.end(), p, p + sizeof(T));
  }
  void PutBytes(const void* data, std::size_t n) {
    const auto* p = static_cast<const char*>(data);
    bytes_.insert(bytes_.end(), p, p + n);
  }
  const std::vector<char>& bytes() const { return bytes_; }

 private:
  std::vector<char> bytes_;
};

class Cursor {
 public:
  Cursor(const char* data, std::size_t size) : p_(data), end_(data + size) {}
  template <typename T>
  bool Get(T* v) {
    if (static_cast<std::size_t>(end_ - p_) < sizeof(T)) return false;
    std::memcpy(v, p_, sizeof(T));
    p_ += sizeof(T);
    return true;
  }
  bool GetBytes(void* out, std::size_t n) {
    if (static_cast<std::size_t>(end_ - p_) < n) return false;
    if (n == 0) return true;  // `out` may be an empty vector's null data(): no memcpy
    std::memcpy(out, p_, n);
    p_ += n;
    return true;
  }
  std::size_t left() const { return static_cast<std::size_t>(end_ - p_); }

 private:
  const char* p_;
  const char* end_;
};

void PutString(std::ofstream& out, const std::string& s, util::Checksum64Stream* sum) {
  const std::uint64_t n = s.size();
  out.write(reinterpret_cast<const char*>(&n), sizeof(n));
  out.write(s.data(), static_cast<std::streamsize>(s.size()));
  sum->Update(s.data(), s.size());
}

bool GetString(std::ifstream& in, std::string* s, util::Checksum64Stream* sum) {
  std::uint64_t n = 0;
  if (!in.read(reinterpret_cast<char*>(&n), sizeof(n)) || n > kMaxString) return false;
  s->resize(n);
  if (!in.read(s->data(), static_cast<std::streamsize>(n))) return false;
  sum->Update(s->data(), s->size());
  return true;
}

}  // namespace

absl::StatusOr<std::unique_ptr<RawlogWriter>> RawlogWriter::Create(const std::string& path,
                                                                   const Scenario& scenario) {
  std::unique_ptr<RawlogWriter> w(new RawlogWriter());
  w->path_ = path;
  w->out_.open(path, std::ios::binary | std::ios::trunc);
  if (!w->out_) return absl::PermissionDeniedError(absl::StrCat(path, ": cannot create rawlog"));
  w->out_.write(kMagic, sizeof(kMagic));
  const std::uint32_t version = kVersion, zero = 0;
  w->out_.write(reinterpret_cast<const char*>(&version), sizeof(version));
  w->out_.write(reinterpret_cast<const char*>(&zero), sizeof(zero));
  util::Checksum64Stream sum;
  PutString(w->out_, scenario.source, &sum);
  PutString(w->out_, scenario.yaml_text, &sum);
  PutString(w->out_, scenario.robot_text, &sum);
  const std::uint64_t digest = sum.Digest();
  w->out_.write(reinterpret_cast<const char*>(&digest), sizeof(digest));
  if (!w->out_) return absl::DataLossError(absl::StrCat(path, ": write failed"));
  return w;
}

RawlogWriter::~RawlogWriter() {
  if (out_.is_open()) out_.close();
}

absl::Status RawlogWriter::Write(const sensors::SensorBundle& b) {
  if (!out_.is_open()) return absl::FailedPreconditionError(absl::StrCat(path_, ": closed"));
  Buf p;
  p.Put<std::int64_t>(b.stamp_ns);
  p.Put<std::uint32_t>(b.joints ? 1u : 0u);
  if (b.joints) {
    p.Put<std::uint32_t>(static_cast<std::uint32_t>(b.joints->q.size()));
    p.PutBytes(b.joints->q.data(), b.joints->q.size() * sizeof(double));
  }
  p.Put<std::uint32_t>(static_cast<std::uint32_t>(b.frames.size()));
  for (const sensors::SensorFrame& f : b.frames) {
    p.Put<std::uint32_t>(static_cast<std::uint32_t>(f.kind));
    p.Put<std::uint32_t>(static_cast<std::uint32_t>(f.sensor));
    p.Put<std::int64_t>(f.stamp_ns);
    switch (f.kind) {
      case sensors::SensorKind::kTof:
        if (f.depth.depth_m.size() != static_cast<std::size_t>(f.depth.width) * f.depth.height) {
          return absl::InvalidArgumentError("depth frame: size does not match width x height");
        }
        p.Put<std::int32_t>(f.depth.width);
        p.Put<std::int32_t>(f.depth.height);
        p.PutBytes(f.depth.depth_m.data(), f.depth.depth_m.size() * sizeof(float));
        break;
      case sensors::SensorKind::kRgb: {
        if (f.bgr.type() != CV_8UC3) return absl::InvalidArgumentError("rgb frame: need CV_8UC3");
        p.Put<std::int32_t>(f.bgr.cols);
        p.Put<std::int32_t>(f.bgr.rows);
        for (int r = 0; r < f.bgr.rows; ++r)
          p.PutBytes(f.bgr.ptr(r), static_cast<std::size_t>(f.bgr.cols) * 3);
        break;
      }
      case sensors::SensorKind::kLidar:
        p.Put<double>(f.scan.angle_min_rad);
        p.Put<double>(f.scan.angle_increment_rad);
        p.Put<std::uint32_t>(static_cast<std::uint32_t>(f.scan.ranges_m.size()));
        p.PutBytes(f.scan.ranges_m.data(), f.scan.ranges_m.size() * sizeof(float));
        break;
    }
  }
  const std::uint32_t tag = kBundleTag;
  const std::uint64_t n = p.bytes().size();
  const std::uint64_t sum = util::Checksum64(p.bytes().data(), p.bytes().size());
  out_.write(reinterpret_cast<const char*>(&tag), sizeof(tag));
  out_.write(reinterpret_cast<const char*>(&n), sizeof(n));
  out_.write(reinterpret_cast<const char*>(&sum), sizeof(sum));
  out_.write(p.bytes().data(), static_cast<std::streamsize>(n));
  if (!out_) return absl::DataLossError(absl::StrCat(path_, ": write failed"));
  ++bundles_;
  return absl::OkStatus();
}

absl::Status RawlogWriter::Close() {
  if (!out_.is_open()) return absl::OkStatus();
  out_.flush();
  const bool ok = static_cast<bool>(out_);
  out_.close();
  if (!ok) return absl::DataLossError(absl::StrCat(path_, ": flush failed"));
  return absl::OkStatus();
}

absl::StatusOr<std::unique_ptr<RawlogReader>> RawlogReader::Open(const std::string& path) {
  std::unique_ptr<RawlogReader> r(new RawlogReader());
  r->path_ = path;
  r->in_.open(path, std::ios::binary);
  if (!r->in_) return absl::NotFoundError(absl::StrCat(path, ": cannot open rawlog"));
  char magic[8];
  std::uint32_t version = 0, zero = 0;
  if (!r->in_.read(magic, sizeof(magic)) || std::memcmp(magic, kMagic, sizeof(kMagic)) != 0) {
    return absl::DataLossError(absl::StrCat(path, ": not an ilot rawlog (bad magic)"));
  }
  r->in_.read(reinterpret_cast<char*>(&version), sizeof(version));
  r->in_.read(reinterpret_cast<char*>(&zero), sizeof(zero));
  if (!r->in_ || version != kVersion) {
    return absl::DataLossError(
        absl::StrFormat("%s: unsupported rawlog version %d (want %d)", path, version, kVersion));
  }
  util::Checksum64Stream sum;
  std::uint64_t digest = 0;
  if (!GetString(r->in_, &r->source_, &sum) || !GetString(r->in_, &r->yaml_, &sum) ||
      !GetString(r->in_, &r->robot_yaml_, &sum) ||
      !r->in_.read(reinterpret_cast<char*>(&digest), sizeof(digest))) {
    return absl::DataLossError(absl::StrCat(path, ": truncated header"));
  }
  if (digest != sum.Digest())
    return absl::DataLossError(absl::StrCat(path, ": header checksum mismatch"));
  return r;
}

absl::StatusOr<Scenario> RawlogReader::LoadScenario() const {
  return Scenario::Parse(yaml_, source_, robot_yaml_);
}

absl::StatusOr<std::optional<sensors::SensorBundle>> RawlogReader::Next() {
  const std::streamoff offset = in_.tellg();
  std::uint32_t tag = 0;
  if (!in_.read(reinterpret_cast<char*>(&tag), sizeof(tag))) {
    if (in_.gcount() == 0) return std::optional<sensors::SensorBundle>();  // clean end
    return absl::DataLossError(absl::StrFormat("%s: truncated record at byte %d", path_, offset));
  }
  auto bad = [&](const std::string& what) {
    return absl::DataLossError(absl::StrFormat("%s: record at byte %d: %s", path_, offset, what));
  };
  std::uint64_t n = 0, sum = 0;
  if (tag != kBundleTag) return bad("bad record tag");
  if (!in_.read(reinterpret_cast<char*>(&n), sizeof(n)) ||
      !in_.read(reinterpret_cast<char*>(&sum), sizeof(sum))) {
    return bad("truncated record header");
  }
  if (n > kMaxPayload) return bad("payload too large");
  std::vector<char> payload(n);
  if (!in_.read(payload.data(), static_cast<std::streamsize>(n))) return bad("truncated payload");
  if (util::Checksum64(payload.data(), payload.size()) != sum) return bad("checksum mismatch");

  Cursor c(payload.data(), payload.size());
  sensors::SensorBundle b;
  std::uint32_t flags = 0, frames = 0;
  if (!c.Get(&b.stamp_ns) || !c.Get(&flags)) return bad("short payload");
  if (flags & 1u) {
    std::uint32_t nq = 0;
    if (!c.Get(&nq) || nq > 64) return bad("bad joint count");
    sensors::JointState js{b.stamp_ns, std::vector<double>(nq)};
    if (!c.GetBytes(js.q.data(), nq * sizeof(double))) return bad("short joint state");
    b.joints = std::move(js);
  }
  if (!c.Get(&frames) || frames > 4096) return bad("bad frame count");
  for (std::uint32_t i = 0; i < frames; ++i) {
    sensors::SensorFrame f;
    std::uint32_t kind = 0, sensor = 0;
    if (!c.Get(&kind) || !c.Get(&sensor) || !c.Get(&f.stamp_ns) || kind > 2)
      return bad("bad frame header");
    f.kind = static_cast<sensors::SensorKind>(kind);
    f.sensor = static_cast<int>(sensor);
    if (f.kind == sensors::SensorKind::kTof || f.kind == sensors::SensorKind::kRgb) {
      std::int32_t w = 0, h = 0;
      if (!c.Get(&w) || !c.Get(&h) || w <= 0 || h <= 0 || w > 8192 || h > 8192)
        return bad("bad image size");
      const std::size_t px = static_cast<std::size_t>(w) * static_cast<std::size_t>(h);
      if (f.kind == sensors::SensorKind::kTof) {
        f.depth.width = w;
        f.depth.height = h;
        f.depth.depth_m.resize(px);
        if (!c.GetBytes(f.depth.depth_m.data(), px * sizeof(float)))
          return bad("short depth image");
      } else {
        f.bgr.create(h, w, CV_8UC3);
        for (int r = 0; r < h; ++r) {
          if (!c.GetBytes(f.bgr.ptr(r), static_cast<std::size_t>(w) * 3))
            return bad("short rgb image");
        }
      }
    } else {
      std::uint32_t beams = 0;
      if (!c.Get(&f.scan.angle_min_rad) || !c.Get(&f.scan.angle_increment_rad) || !c.Get(&beams) ||
          beams > 100000) {
        return bad("bad scan header");
      }
      f.scan.ranges_m.resize(beams);
      if (!c.GetBytes(f.scan.ranges_m.data(), beams * sizeof(float))) return bad("short scan");
    }
    b.frames.push_back(std::move(f));
  }
  if (c.left() != 0) return bad("trailing bytes in payload");
  return std::optional<sensors::SensorBundle>(std::move(b));
}

}  // namespace ilot::scenario
