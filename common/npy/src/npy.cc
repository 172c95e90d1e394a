#include "ilot/npy/npy.h"

#include <cctype>
#include <cstring>
#include <fstream>
#include <limits>
#include <map>
#include <sstream>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"

namespace ilot::npy {
namespace {

constexpr char kMagic[] = "\x93NUMPY";
constexpr size_t kMagicLen = 6;

// numpy descr strings we accept -> our dtype names. '|' and '<' are both little-endian-safe
// for one-byte types; '=' is native order, which on every platform we target is little.
const std::map<std::string, std::string>& DescrToDtype() {
  static const auto* m = new std::map<std::string, std::string>{
      {"|u1", "uint8"}, {"<u1", "uint8"}, {"u1", "uint8"},    {"=u1", "uint8"},
      {"|b1", "bool"},  {"<b1", "bool"},  {"b1", "bool"},     {"=b1", "bool"},
      {"<i4", "int32"}, {"=i4", "int32"}, {"<f4", "float32"}, {"=f4", "float32"},
  };
  return *m;
}

const char* DtypeToDescr(const std::string& dtype) {
  if (dtype == "uint8") return "|u1";
  if (dtype == "bool") return "|b1";
  if (dtype == "int32") return "<i4";
  if (dtype == "float32") return "<f4";
  return nullptr;
}

// A tiny parser for the Python dict literal in a .npy header, e.g.
//   {'descr': '<f4', 'fortran_order': False, 'shape': (3, 4), }
struct HeaderValue {
  enum Kind { kString, kBool, kTuple } kind = kString;
  std::string str;
  bool boolean = false;
  std::vector<int64_t> tuple;
};

class HeaderParser {
 public:
  explicit HeaderParser(const std::string& text) : s_(text) {}

  absl::Status Parse(std::map<std::string, HeaderValue>& out) {
    SkipSpace();
    if (!Eat('{')) return Error("expected '{'");
    while (true) {
      SkipSpace();
      if (Eat('}')) break;
      std::string key;
      if (auto st = ParseString(key); !st.ok()) return st;
      SkipSpace();
      if (!Eat(':')) return Error("expected ':' after key");
      SkipSpace();
      HeaderValue v;
      if (auto st = ParseValue(v); !st.ok()) return st;
      if (out.count(key) != 0) return Error(absl::StrCat("duplicate key '", key, "'"));
      out[key] = std::move(v);
      SkipSpace();
      if (Eat(',')) continue;
      SkipSpace();
      if (Eat('}')) break;
      return Error("expected ',' or '}'");
    }
    SkipSpace();
    if (pos_ != s_.size()) return Error("trailing characters after the dict");
    return absl::OkStatus();
  }

 private:
  absl::Status Error(const std::string& what) const {
    return absl::InvalidArgumentError(absl::StrCat("bad header: ", what, " at offset ", pos_));
  }
  void SkipSpace() {
    while (pos_ < s_.size() && std::isspace(static_cast<unsigned char>(s_[pos_])) != 0) ++pos_;
  }
  bool Eat(char c) {
    if (pos_ < s_.size() && s_[pos_] == c) {
      ++pos_;
      return true;
    }
    return false;
  }
  absl::Status ParseString(std::string& out) {
    if (pos_ >= s_.size() || (s_[pos_] != '\'' && s_[pos_] != '"')) {
      return Error("expected a quoted string");
    }
    const char quote = s_[pos_++];
    const size_t end = s_.find(quote, pos_);
    if (end == std::string::npos) return Error("unterminated string");
    out = s_.substr(pos_, end - pos_);
    pos_ = end + 1;
    return absl::OkStatus();
  }
  absl::Status ParseValue(HeaderValue& v) {
    if (pos_ >= s_.size()) return Error("expected a value");
    const char c = s_[pos_];
    if (c == '\'' || c == '"') {
      v.kind = HeaderValue::kString;
      return ParseString(v.str);
    }
    if (s_.compare(pos_, 4, "True") == 0) {
      v.kind = HeaderValue::kBool;
      v.boolean = true;
      pos_ += 4;
      return absl::OkStatus();
    }
    if (s_.compare(pos_, 5, "False") == 0) {
      v.kind = HeaderValue::kBool;
      v.boolean = false;
      pos_ += 5;
      return absl::OkStatus();
    }
    if (c == '(') {
      ++pos_;
      v.kind = HeaderValue::kTuple;
      while (true) {
        SkipSpace();
        if (Eat(')')) break;
        int64_t n = 0;
        bool any = false;
        while (pos_ < s_.size() && std::isdigit(static_cast<unsigned char>(s_[pos_])) != 0) {
          if (n > (std::numeric_limits<int64_t>::max() - 9) / 10) return Error("dimension too big");
          n = n * 10 + (s_[pos_++] - '0');
          any = true;
        }
        if (!any) return Error("expected a non-negative integer in the shape");
        // Python 2 headers may write 3L.
        if (pos_ < s_.size() && s_[pos_] == 'L') ++pos_;
        v.tuple.push_back(n);
        SkipSpace();
        if (Eat(',')) continue;
        SkipSpace();
        if (Eat(')')) break;
        return Error("expected ',' or ')' in the shape");
      }
      return absl::OkStatus();
    }
    return Error("unsupported value");
  }

  const std::string& s_;
  size_t pos_ = 0;
};

uint32_t ReadLe(const std::string& b, size_t at, int bytes) {
  uint32_t v = 0;
  for (int i = bytes - 1; i >= 0; --i) v = (v << 8) | static_cast<uint8_t>(b[at + i]);
  return v;
}

absl::Status CheckShape(const std::vector<int64_t>& shape, int64_t item, int64_t* elements) {
  if (shape.size() > static_cast<size_t>(kMaxNpyDims)) {
    return absl::InvalidArgumentError(
        absl::StrCat(shape.size(), " dimensions, at most ", kMaxNpyDims, " are supported"));
  }
  int64_t n = 1;
  for (const int64_t d : shape) {
    if (d < 0) return absl::InvalidArgumentError("negative dimension");
    if (d != 0 && n > std::numeric_limits<int64_t>::max() / item / d) {
      return absl::InvalidArgumentError("array too large");
    }
    n *= d;
  }
  *elements = n;
  return absl::OkStatus();
}

}  // namespace

int64_t NpyArray::Elements() const {
  int64_t n = 1;
  for (const int64_t d : shape) n *= d;
  return n;
}

int ItemSize(const std::string& dtype) {
  if (dtype == "uint8" || dtype == "bool") return 1;
  if (dtype == "int32" || dtype == "float32") return 4;
  return 0;
}

absl::StatusOr<NpyArray> ParseNpy(const std::string& name, const std::string& bytes) {
  auto fail = [&name](const absl::Status& st) {
    return absl::Status(st.code(), absl::StrCat(name, ": ", st.message()));
  };
  if (bytes.size() < kMagicLen + 2 || std::memcmp(bytes.data(), kMagic, kMagicLen) != 0) {
    return fail(absl::InvalidArgumentError("not a .npy file (bad magic)"));
  }
  const int major = static_cast<uint8_t>(bytes[6]);
  const int len_bytes = major == 1 ? 2 : (major == 2 || major == 3) ? 4 : 0;
  if (len_bytes == 0) {
    return fail(absl::InvalidArgumentError(
        absl::StrCat("unsupported .npy version ", major, ".", static_cast<int>(bytes[7]))));
  }
  const size_t prefix = kMagicLen + 2 + static_cast<size_t>(len_bytes);
  if (bytes.size() < prefix) return fail(absl::DataLossError("truncated file (in the header)"));
  const size_t header_len = ReadLe(bytes, kMagicLen + 2, len_bytes);
  if (bytes.size() < prefix + header_len) {
    return fail(absl::DataLossError(absl::StrCat("truncated file: header says ", header_len,
                                                 " bytes, file has ", bytes.size() - prefix)));
  }
  std::map<std::string, HeaderValue> dict;
  if (auto st = HeaderParser(bytes.substr(prefix, header_len)).Parse(dict); !st.ok()) {
    return fail(st);
  }
  const auto descr = dict.find("descr");
  const auto fortran = dict.find("fortran_order");
  const auto shape = dict.find("shape");
  if (descr == dict.end() || descr->second.kind != HeaderValue::kString) {
    return fail(absl::InvalidArgumentError("bad header: no string 'descr'"));
  }
  if (fortran == dict.end() || fortran->second.kind != HeaderValue::kBool) {
    return fail(absl::InvalidArgumentError("bad header: no boolean 'fortran_order'"));
  }
  if (shape == dict.end() || shape->second.kind != HeaderValue::kTuple) {
    return fail(absl::InvalidArgumentError("bad header: no tuple 'shape'"));
  }
  const auto dt = DescrToDtype().find(descr->second.str);
  if (dt == DescrToDtype().end()) {
    return fail(absl::InvalidArgumentError(
        absl::StrCat("unsupported dtype '", descr->second.str,
                     "' (supported: uint8, bool, little-endian int32 and float32)")));
  }
  if (fortran->second.boolean) {
    return fail(absl::InvalidArgumentError(
        "fortran_order is True; only C-order arrays are supported (use np.ascontiguousarray)"));
  }
  NpyArray out;
  out.dtype = dt->second;
  out.shape = shape->second.tuple;
  const int64_t item = ItemSize(out.dtype);
  int64_t elements = 0;
  if (auto st = CheckShape(out.shape, item, &elements); !st.ok()) return fail(st);
  const size_t want = static_cast<size_t>(elements * item);
  const size_t have = bytes.size() - prefix - header_len;
  if (have < want) {
    return fail(absl::DataLossError(absl::StrCat("truncated file: shape (",
                                                 absl::StrJoin(out.shape, ", "), ") of ", out.dtype,
                                                 " needs ", want, " data bytes, file has ", have)));
  }
  if (have > want) {
    return fail(absl::DataLossError(
        absl::StrCat(have - want, " unexpected bytes after the data (corrupt file?)")));
  }
  out.data.assign(bytes.begin() + static_cast<std::ptrdiff_t>(prefix + header_len), bytes.end());
  return out;
}

absl::StatusOr<NpyArray> ReadNpy(const std::string& path) {
  std::ifstream in(path, std::ios::binary | std::ios::ate);
  if (!in) return absl::NotFoundError(absl::StrCat(path, ": cannot open for reading"));
  const std::streamoff size = in.tellg();
  if (size < 0) return absl::DataLossError(absl::StrCat(path, ": cannot determine the size"));
  std::string bytes(static_cast<size_t>(size), '\0');
  in.seekg(0);
  in.read(bytes.data(), size);
  if (!in) return absl::DataLossError(absl::StrCat(path, ": read error"));
  return ParseNpy(path, bytes);
}

absl::StatusOr<std::string> SerializeNpy(const std::string& dtype,
                                         const std::vector<int64_t>& shape, const void* data) {
  const char* descr = DtypeToDescr(dtype);
  if (descr == nullptr) {
    return absl::InvalidArgumentError(absl::StrCat("unsupported dtype '", dtype, "'"));
  }
  const int64_t item = ItemSize(dtype);
  int64_t elements = 0;
  if (auto st = CheckShape(shape, item, &elements); !st.ok()) return st;
  if (data == nullptr && elements > 0) return absl::InvalidArgumentError("null data");
  const std::string shape_str =
      absl::StrCat("(", absl::StrJoin(shape, ", "), shape.size() == 1 ? ",)" : ")");
  std::string header =
      absl::StrCat("{'descr': '", descr, "', 'fortran_order': False, 'shape': ", shape_str, ", }");
  // Pad with spaces so the data starts on a 64-byte boundary; the header ends with '\n'.
  int len_bytes = 2;
  size_t total = kMagicLen + 2 + 2 + header.size() + 1;
  if (header.size() + 1 + 63 > 65535) {
    len_bytes = 4;
    total = kMagicLen + 2 + 4 + header.size() + 1;
  }
  header.append((64 - total % 64) % 64, ' ');
  header.push_back('\n');
  std::string out(kMagic, kMagicLen);
  out.push_back(static_cast<char>(len_bytes == 2 ? 1 : 2));
  out.push_back(0);
  const uint32_t hl = static_cast<uint32_t>(header.size());
  for (int i = 0; i < len_bytes; ++i) out.push_back(static_cast<char>((hl >> (8 * i)) & 0xff));
  out += header;
  out.append(static_cast<const char*>(data), static_cast<size_t>(elements * item));
  return out;
}

absl::Status WriteNpy(const std::string& path, const std::string& dtype,
                      const std::vector<int64_t>& shape, const void* data) {
  auto bytes = SerializeNpy(dtype, shape, data);
  if (!bytes.ok()) {
    return absl::Status(bytes.status().code(), absl::StrCat(path, ": ", bytes.status().message()));
  }
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) return absl::InternalError(absl::StrCat(path, ": cannot open for writing"));
  out.write(bytes->data(), static_cast<std::streamsize>(bytes->size()));
  out.close();
  if (!out) return absl::InternalError(absl::StrCat(path, ": write failed"));
  return absl::OkStatus();
}

absl::Status WriteNpy(const std::string& path, const NpyArray& array) {
  const int64_t need = array.Elements() * ItemSize(array.dtype);
  if (ItemSize(array.dtype) != 0 && static_cast<int64_t>(array.data.size()) != need) {
    return absl::InvalidArgumentError(
        absl::StrCat(path, ": data has ", array.data.size(), " bytes, shape needs ", need));
  }
  return WriteNpy(path, array.dtype, array.shape, array.data.data());
}

}  // namespace ilot::npy
