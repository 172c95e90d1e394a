// Reading YAML files with errors that name the file, the line:column and the field, e.g.
// "robots/x.yaml:12:46: bodies[0].shapes[0].radius: negative radius -0.1". Shared by the robot,
// scenario and scene loaders.
//   ilot::util::YamlReader rd(path);
//   ILOT_ASSIGN_OR_RETURN(double r, rd.Positive(node, "radius", "bodies[0]", std::nullopt));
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

  absl::Status Error(const YAML::Node& n, const std::string& field, const std::string& msg) const {
    if (n.IsDefined() && n.Mark().line >= 0) {
      return absl::InvalidArgumentError(absl::StrFormat(
          "%s:%d:%d: %s: %s", source_, n.Mark().line + 1, n.Mark().column + 1, field, msg));
    }
    return absl::InvalidArgumentError(absl::StrFormat("%s: %s: %s", source_, field, msg));
  }

  /// Rejects keys outside `allowed` (catches typos such as `rate_Hz`).
  absl::Status Keys(const YAML::Node& n, const std::string& field,
                    const std::set<std::string>& allowed) const {
    if (!n.IsMap()) return Error(n, field, "expected a map");
    for (const auto& kv : n) {
      const std::string key = kv.first.as<std::string>();
      if (!allowed.contains(key)) {
        return Error(kv.first, field + "." + key,
                     absl::StrCat("unknown field (allowed: ", absl::StrJoin(allowed, ", "), ")"));
      }
    }
    return absl::OkStatus();
  }

  absl::StatusOr<double> Number(const YAML::Node& parent, const std::string& key,
                                const std::string& field, std::optional<double> fallback) const {
    const YAML::Node n = parent[key];
    if (!n.IsDefined()) {
      if (fallback) return *fallback;
      return Error(parent, field + "." + key, "required field is missing");
    }
    try {
      const double v = n.as<double>();
      if (!std::isfinite(v)) return Error(n, field + "." + key, "must be a finite number");
      return v;
    } catch (const YAML::Exception&) {
      return Error(n, field + "." + key, "expected a number");
    }
  }

  absl::StatusOr<double> Positive(const YAML::Node& parent, const std::string& key,
                                  const std::string& field, std::optional<double> fallback) const {
    double v = 0;
    ILOT_ASSIGN_OR_RETURN(v, Number(parent, key, field, fallback));
    if (v <= 0) return Error(parent[key], field + "." + key, absl::StrCat("must be > 0, got ", v));
    return v;
  }

  absl::StatusOr<double> Fraction(const YAML::Node& parent, const std::string& key,
                                  const std::string& field, double fallback) const {
    double v = 0;
    ILOT_ASSIGN_OR_RETURN(v, Number(parent, key, field, fallback));
    if (v < 0 || v > 1) {
      return Error(parent[key], field + "." + key, absl::StrCat("must be in [0, 1], got ", v));
    }
    return v;
  }

  absl::StatusOr<int> Int(const YAML::Node& parent, const std::string& key,
                          const std::string& field, std::optional<int> fallback) const {
    const YAML::Node n = parent[key];
    if (!n.IsDefined()) {
      if (fallback) return *fallback;
      return Error(parent, field + "." + key, "required field is missing");
    }
    try {
      return n.as<int>();
    } catch (const YAML::Exception&) {
      return Error(n, field + "." + key, "expected an integer");
    }
  }

  absl::StatusOr<bool> Bool(const YAML::Node& parent, const std::string& key,
                            const std::string& field, bool fallback) const {
    const YAML::Node n = parent[key];
    if (!n.IsDefined()) return fallback;
    try {
      return n.as<bool>();
    } catch (const YAML::Exception&) {
      return Error(n, field + "." + key, "expected true or false");
    }
  }

  absl::StatusOr<std::vector<double>> List(const YAML::Node& parent, const std::string& key,
                                           const std::string& field, int size) const {
    const YAML::Node n = parent[key];
    if (!n.IsDefined()) return Error(parent, field + "." + key, "required field is missing");
    if (!n.IsSequence() || (size > 0 && static_cast<int>(n.size()) != size)) {
      return Error(n, field + "." + key, absl::StrCat("expected a list of ", size, " numbers"));
    }
    std::vector<double> v;
    for (std::size_t i = 0; i < n.size(); ++i) {
      try {
        v.push_back(n[i].as<double>());
      } catch (const YAML::Exception&) {
        return Error(n[i], absl::StrCat(field, ".", key, "[", i, "]"), "expected a number");
      }
      if (!std::isfinite(v.back())) {
        return Error(n[i], absl::StrCat(field, ".", key, "[", i, "]"), "must be finite");
      }
    }
    return v;
  }

  absl::StatusOr<Eigen::Vector3d> Vec3(const YAML::Node& parent, const std::string& key,
                                       const std::string& field,
                                       std::optional<Eigen::Vector3d> fallback) const {
    if (!parent[key].IsDefined() && fallback) return *fallback;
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
    const YAML::Node n = parent[key];
    if (!n.IsDefined()) return Error(parent, field + "." + key, "required field is missing");
    if (!n.IsSequence() || n.size() < min_points) {
      return Error(n, field + "." + key,
                   absl::StrCat("expected a list of at least ", min_points, " [x, y] points"));
    }
    std::vector<Eigen::Vector2d> pts;
    for (std::size_t i = 0; i < n.size(); ++i) {
      std::vector<double> v;
      if (!n[i].IsSequence() || n[i].size() != 2) {
        return Error(n[i], absl::StrCat(field, ".", key, "[", i, "]"), "expected [x, y]");
      }
      for (int c = 0; c < 2; ++c) {
        try {
          v.push_back(n[i][c].as<double>());
        } catch (const YAML::Exception&) {
          return Error(n[i][c], absl::StrCat(field, ".", key, "[", i, "]"), "expected a number");
        }
      }
      pts.emplace_back(v[0], v[1]);
    }
    return pts;
  }

  absl::StatusOr<std::string> String(const YAML::Node& parent, const std::string& key,
                                     const std::string& field,
                                     std::optional<std::string> fallback) const {
    const YAML::Node n = parent[key];
    if (!n.IsDefined()) {
      if (fallback) return *fallback;
      return Error(parent, field + "." + key, "required field is missing");
    }
    if (!n.IsScalar()) return Error(n, field + "." + key, "expected a string");
    return n.as<std::string>();
  }

 protected:
  std::string source_;
};

/// Parses YAML text into a map node; syntax errors name the source and line:column.
absl::StatusOr<YAML::Node> ParseYamlMap(const std::string& text, const std::string& source);
/// Reads a whole text file (NotFound naming the path).
absl::StatusOr<std::string> ReadTextFile(const std::string& path);

}  // namespace ilot::util
