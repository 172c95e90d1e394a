#include "ilot/util/cli.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>

#include "absl/strings/str_cat.h"

namespace ilot::cli {

std::vector<Command>& Registry() {
  static std::vector<Command> registry;
  return registry;
}

Registrar::Registrar(std::string name, std::string help, CommandMain run) {
  Registry().push_back({std::move(name), std::move(help), run});
}

int Dispatch(const char* program, int argc, char** argv) {
  auto& reg = Registry();
  std::sort(reg.begin(), reg.end(), [](const auto& a, const auto& b) { return a.name < b.name; });
  const std::string first = argc >= 2 ? argv[1] : "";
  if (first.empty() || first == "--help" || first == "-h" || first == "help") {
    std::fprintf(stderr, "usage: %s COMMAND [args]\n", program);
    for (const auto& c : reg) std::fprintf(stderr, "  %-10s %s\n", c.name.c_str(), c.help.c_str());
    return first.empty() ? 2 : 0;
  }
  Args args(argv + 2, argv + argc);
  for (const auto& c : reg) {
    if (c.name == first) return c.run(args);
  }
  std::fprintf(stderr, "%s: unknown command '%s' (try --help)\n", program, first.c_str());
  return 2;
}

bool HasFlag(const Args& args, const std::string& flag) {
  return std::find(args.begin(), args.end(), flag) != args.end();
}

std::optional<std::string> Flag(const Args& args, const std::string& name) {
  const std::string eq = name + "=";
  for (size_t i = 0; i < args.size(); ++i) {
    if (args[i].rfind(eq, 0) == 0) return args[i].substr(eq.size());
    if (args[i] == name && i + 1 < args.size()) return args[i + 1];
  }
  return std::nullopt;
}

std::string FlagOr(const Args& args, const std::string& name, const std::string& fallback) {
  return Flag(args, name).value_or(fallback);
}

Args Positionals(const Args& args, const std::vector<std::string>& switches) {
  Args out;
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (a.rfind("--", 0) == 0) {
      const bool is_switch = std::find(switches.begin(), switches.end(), a) != switches.end();
      if (!is_switch && a.find('=') == std::string::npos) ++i;  // skip the flag's value
      continue;
    }
    out.push_back(a);
  }
  return out;
}

absl::StatusOr<double> ParseDouble(const std::string& text, const std::string& what) {
  double v = 0;
  const char* end = text.data() + text.size();
  const auto [ptr, ec] = std::from_chars(text.data(), end, v);
  if (text.empty() || ec != std::errc() || ptr != end) {
    return absl::InvalidArgumentError(absl::StrCat(what, ": '", text, "' is not a number"));
  }
  if (!std::isfinite(v)) {
    return absl::InvalidArgumentError(absl::StrCat(what, ": '", text, "' is not a finite number"));
  }
  return v;
}

absl::StatusOr<int64_t> ParseInt(const std::string& text, const std::string& what, int64_t min,
                                 int64_t max) {
  int64_t v = 0;
  const char* end = text.data() + text.size();
  const auto [ptr, ec] = std::from_chars(text.data(), end, v);
  if (text.empty() || ec == std::errc::invalid_argument || ptr != end) {
    return absl::InvalidArgumentError(absl::StrCat(what, ": '", text, "' is not an integer"));
  }
  if (ec == std::errc::result_out_of_range || v < min || v > max) {
    return absl::InvalidArgumentError(
        absl::StrCat(what, ": ", text, " is outside [", min, ", ", max, "]"));
  }
  return v;
}

absl::StatusOr<double> FlagDouble(const Args& args, const std::string& name, double fallback) {
  const std::optional<std::string> v = Flag(args, name);
  if (!v) return fallback;
  return ParseDouble(*v, name);
}

absl::StatusOr<int> FlagInt(const Args& args, const std::string& name, int fallback, int min,
                            int max) {
  const std::optional<std::string> v = Flag(args, name);
  if (!v) return fallback;
  absl::StatusOr<int64_t> n = ParseInt(*v, name, min, max);
  if (!n.ok()) return n.status();
  return static_cast<int>(*n);
}

int UsageError(const std::string& program, const absl::Status& status) {
  std::fprintf(stderr, "%s: %s\n", program.c_str(), std::string(status.message()).c_str());
  return 2;
}

}  // namespace ilot::cli
