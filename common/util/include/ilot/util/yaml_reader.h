// Reading YAML files with errors that name the file, the line:column and the field, e.g.
// "robots/x.yaml:12:46: bodies[0].shapes[0].radius: negative radius -0.1". Shared by the robot,
// scenario and scene loaders (the one YAML reader of the tree).
//   return ilot::util::ReadYaml<Part>(text, path, [](const YamlReader& rd, const YAML::Node& root)
//                                     -> absl::StatusOr<Part> {
//     ILOT_RETURN_IF_ERROR(rd.Keys(root, "part", {"name", "radius"}));
//     ILOT_ASSIGN_OR_RETURN(double r, rd.Positive(root, "radius", "part", std::nullopt));
//     ...
//   });
// Every accessor checks the node's kind (a list where a number belongs, a map where a name
// belongs, a list used as a map key) and returns InvalidArgument naming file:line:column and the
// field; ReadYaml turns any yaml-cpp exception left over into such a Status too.
#pragma once
#include <yaml-cpp/yaml.h>

#include <Eigen/Core>
#include <cmath>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "ilot/util/status_macros.h"

namespace ilot::util {

class YamlReader {
 public:
  explicit YamlReader(std::string source) : source_(std::move(source)) {}

  const std::string& source() const { return source_; }

  absl::Status Error(const YAML::Node& n, const std::string& field, const std::string& msg) const {
    if (n.IsDefined()) return ErrorAt(n.Mark(), field, msg);
    return ErrorAt(YAML::Mark::null_mark(), field, msg);
  }
  absl::Status ErrorAt(const YAML::Mark& m, const std::string& field,
                       const std::string& msg) const {
    const std::string where = field.empty() ? "" : field + ": ";
    if (m.line >= 0) {
      return absl::InvalidArgumentError(
          absl::StrFormat("%s:%d:%d: %s%s", source_, m.line + 1, m.column + 1, where, msg));
    }
    return absl::InvalidArgumentError(absl::StrFormat("%s: %s%s", source_, where, msg));
  }

  /// Rejects keys outside `allowed` (catches typos such as `rate_Hz`), keys given twice (YAML
  /// would silently use the first) and keys that are not plain names (a list used as a key).
  absl::Status Keys(const YAML::Node& n, const std::string& field,
                    const std::set<std::string>& allowed) const {
    if (!n.IsMap()) return Error(n, field, "expected a map");
    std::set<std::string> seen;
    for (const auto& kv : n) {
      std::string key;
      ILOT_ASSIGN_OR_RETURN(key, Name(kv.first, field));
      if (!allowed.contains(key)) {
        return Error(kv.first, field + "." + key,
                     absl::StrCat("unknown field (allowed: ", absl::StrJoin(allowed, ", "), ")"));
      }
      if (!seen.insert(key).second) return Error(kv.first, field + "." + key, "duplicate field");
    }
    return absl::OkStatus();
  }

  /// A scalar node's text (a map key, a list item naming something).
  absl::StatusOr<std::string> Name(const YAML::Node& n, const std::string& field) const {
    if (!n.IsScalar()) return Error(n, field, "expected a name, not a list or a map");
    return n.Scalar();
  }

  /// Names in the list parent[key]; empty when the key is absent.
  absl::StatusOr<std::vector<std::string>> Names(const YAML::Node& parent, const std::string& key,
                                                 const std::string& field) const {
    std::vector<std::string> out;
    const YAML::Node n = Child(parent, key);
    if (!n.IsDefined()) return out;
    if (!n.IsSequence()) return Error(n, field + "." + key, "expected a list of names");
    for (std::size_t i = 0; i < n.size(); ++i) {
      std::string s;
      ILOT_ASSIGN_OR_RETURN(s, Name(n[i], absl::StrCat(field, ".", key, "[", i, "]")));
      out.push_back(std::move(s));
    }
    return out;
  }

  /// The value of a node that must be a finite number.
  absl::StatusOr<double> NumberAt(const YAML::Node& n, const std::string& field) const {
    if (!n.IsScalar()) return Error(n, field, "expected a number");
    try {
      const double v = n.as<double>();
      if (!std::isfinite(v)) return Error(n, field, "must be a finite number");
      return v;
    } catch (const YAML::Exception&) {
      return Error(n, field, "expected a number");
    }
  }

  absl::StatusOr<double> Number(const YAML::Node& parent, const std::string& key,
                                const std::string& field, std::optional<double> fallback) const {
    const YAML::Node n = Child(parent, key);
    if (!n.IsDefined()) {
      if (fallback) return *fallback;
      return Error(parent, field + "." + key, "required field is missing");
    }
    return NumberAt(n, field + "." + key);
  }

  absl::StatusOr<double> Positive(const YAML::Node& parent, const std::string& key,
                                  const std::string& field, std::optional<double> fallback) const {
    double v = 0;
    ILOT_ASSIGN_OR_RETURN(v, Number(parent, key, field, fallback));
    if (v <= 0)
      return Error(Child(parent, key), field + "." + key, absl::StrCat("must be > 0, got ", v));
    return v;
  }

  /// parent[key] (or `fallback` when absent), a finite number in [lo, hi]; the error gives the
  /// range with `unit` ("m", "Hz", ...): the physical limits of the loaders (robots/README.md,
  /// scenarios/README.md).
  absl::StatusOr<double> InRange(const YAML::Node& parent, const std::string& key,
                                 const std::string& field, std::optional<double> fallback,
                                 double lo, double hi, const std::string& unit) const {
    double v = 0;
    ILOT_ASSIGN_OR_RETURN(v, Number(parent, key, field, fallback));
    if (v < lo || v > hi) {
      return Error(Child(parent, key), field + "." + key,
                   absl::StrFormat("%g %s is outside [%g, %g] %s", v, unit, lo, hi, unit));
    }
    return v;
  }

  /// parent[key] as 3 numbers each in [lo, hi] (`fallback` when absent).
  absl::StatusOr<Eigen::Vector3d> Vec3InRange(const YAML::Node& parent, const std::string& key,
                                              const std::string& field,
                                              std::optional<Eigen::Vector3d> fallback, double lo,
                                              double hi, const std::string& unit) const {
    Eigen::Vector3d v;
    ILOT_ASSIGN_OR_RETURN(v, Vec3(parent, key, field, fallback));
    for (int i = 0; i < 3; ++i) {
      if (v[i] < lo || v[i] > hi) {
        const YAML::Node n = Child(parent, key);
        return Error(n.IsSequence() ? n[static_cast<std::size_t>(i)] : n,
                     absl::StrCat(field, ".", key, "[", i, "]"),
                     absl::StrFormat("%g %s is outside [%g, %g] %s", v[i], unit, lo, hi, unit));
      }
    }
    return v;
  }

  absl::StatusOr<double> Fraction(const YAML::Node& parent, const std::string& key,
                                  const std::string& field, double fallback) const {
    double v = 0;
    ILOT_ASSIGN_OR_RETURN(v, Number(parent, key, field, fallback));
    if (v < 0 || v > 1) {
      return Error(Child(parent, key), field + "." + key,
                   absl::StrCat("must be in [0, 1], got ", v));
    }
    return v;
  }

  /// The value of a node that must be an integer.
  absl::StatusOr<int> IntAt(const YAML::Node& n, const std::string& field) const {
    if (!n.IsScalar()) return Error(n, field, "expected an integer");
    try {
      return n.as<int>();
    } catch (const YAML::Exception&) {
      return Error(n, field, "expected an integer");
    }
  }

  absl::StatusOr<int> Int(const YAML::Node& parent, const std::string& key,
                          const std::string& field, std::optional<int> fallback) const {
    const YAML::Node n = Child(parent, key);
    if (!n.IsDefined()) {
      if (fallback) return *fallback;
      return Error(parent, field + "." + key, "required field is missing");
    }
    return IntAt(n, field + "." + key);
  }

  absl::StatusOr<bool> Bool(const YAML::Node& parent, const std::string& key,
                            const std::string& field, bool fallback) const {
    const YAML::Node n = Child(parent, key);
    if (!n.IsDefined()) return fallback;
    if (!n.IsScalar()) return Error(n, field + "." + key, "expected true or false");
    try {
      return n.as<bool>();
    } catch (const YAML::Exception&) {
      return Error(n, field + "." + key, "expected true or false");
    }
  }

  /// parent[key] as a list of numbers (exactly `size` of them when size > 0).
  absl::StatusOr<std::vector<double>> List(const YAML::Node& parent, const std::string& key,
                                           const std::string& field, int size) const {
    const YAML::Node n = Child(parent, key);
    if (!n.IsDefined()) return Error(parent, field + "." + key, "required field is missing");
    if (!n.IsSequence() || (size > 0 && static_cast<int>(n.size()) != size)) {
      return Error(n, field + "." + key,
                   size > 0 ? absl::StrCat("expected a list of ", size, " numbers")
                            : std::string("expected a list of numbers"));
    }
    std::vector<double> v;
    for (std::size_t i = 0; i < n.size(); ++i) {
      double x = 0;
      ILOT_ASSIGN_OR_RETURN(x, NumberAt(n[i], absl::StrCat(field, ".", key, "[", i, "]")));
      v.push_back(x);
    }
    return v;
  }

  /// parent[key], which must be a list of at least `min_size` items. A missing key is an error
  /// when `required`, else an empty list.
  absl::StatusOr<YAML::Node> Seq(const YAML::Node& parent, const std::string& key,
                                 const std::string& field, bool required,
                                 std::size_t min_size = 0) const {
    const YAML::Node n = Child(parent, key);
    if (!n.IsDefined()) {
      if (required) return Error(parent, field, "required field is missing");
      return YAML::Node(YAML::NodeType::Sequence);
    }
    if (!n.IsSequence() || n.size() < min_size) {
      return Error(n, field,
                   min_size > 0 ? std::string("expected a non-empty list") : "expected a list");
    }
    return n;
  }

  /// parent[key] when parent is a map; an undefined node otherwise (no throw on scalars).
  static YAML::Node Child(const YAML::Node& parent, const std::string& key) {
    if (!parent.IsMap()) return YAML::Node(YAML::NodeType::Undefined);
    return parent[key];
  }

  absl::StatusOr<Eigen::Vector3d> Vec3(const YAML::Node& parent, const std::string& key,
                                       const std::string& field,
                                       std::optional<Eigen::Vector3d> fallback) const {
    if (!Child(parent, key).IsDefined() && fallback) return *fallback;
    std::vector<double> v;
    ILOT_ASSIGN_OR_RETURN(v, List(parent, key, field, 3));
    return Eigen::Vector3d(v[0], v[1], v[2]);
  }

  absl::StatusOr<Eigen::Vector2d> Vec2(const YAML::Node& parent, const std::string& key,
                                       const std::string& field) const {
    std::vector<double> v;
    ILOT_ASSIGN_OR_RETURN(v, List(parent, key, field, 2));
    return Eigen::Vector2d(v[0], v[1]);
  }

  absl::StatusOr<std::vector<Eigen::Vector2d>> Polyline(const YAML::Node& parent,
                                                        const std::string& key,
                                                        const std::string& field,
                                                        std::size_t min_points) const {
    const YAML::Node n = Child(parent, key);
    if (!n.IsDefined()) return Error(parent, field + "." + key, "required field is missing");
    if (!n.IsSequence() || n.size() < min_points) {
      return Error(n, field + "." + key,
                   absl::StrCat("expected a list of at least ", min_points, " [x, y] points"));
    }
    std::vector<Eigen::Vector2d> pts;
    for (std::size_t i = 0; i < n.size(); ++i) {
      const std::string fi = absl::StrCat(field, ".", key, "[", i, "]");
      if (!n[i].IsSequence() || n[i].size() != 2) return Error(n[i], fi, "expected [x, y]");
      double x = 0, y = 0;
      ILOT_ASSIGN_OR_RETURN(x, NumberAt(n[i][0], fi));
      ILOT_ASSIGN_OR_RETURN(y, NumberAt(n[i][1], fi));
      pts.emplace_back(x, y);
    }
    return pts;
  }

  absl::StatusOr<std::string> String(const YAML::Node& parent, const std::string& key,
                                     const std::string& field,
                                     std::optional<std::string> fallback) const {
    const YAML::Node n = Child(parent, key);
    if (!n.IsDefined()) {
      if (fallback) return *fallback;
      return Error(parent, field + "." + key, "required field is missing");
    }
    if (!n.IsScalar()) return Error(n, field + "." + key, "expected a string");
    return n.Scalar();
  }

 private:
  std::string source_;
};

/// Parses YAML text into a map node; syntax errors name the source and line:column.
absl::StatusOr<YAML::Node> ParseYamlMap(const std::string& text, const std::string& source);

/// Parses `text` (named `source` in errors) into a map and returns read(reader, root); a
/// yaml-cpp exception escaping `read` becomes InvalidArgument naming source:line:column.
template <class T, class Read>
absl::StatusOr<T> ReadYaml(const std::string& text, const std::string& source, Read&& read) {
  YAML::Node root;
  ILOT_ASSIGN_OR_RETURN(root, ParseYamlMap(text, source));
  const YamlReader rd(source);
  try {
    return read(rd, root);
  } catch (const YAML::Exception& e) {
    return rd.ErrorAt(e.mark, "", e.msg);
  }
}

}  // namespace ilot::util
