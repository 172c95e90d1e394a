#include "ilot/util/cli.h"

#include <algorithm>
#include <cstdio>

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

}  // namespace ilot::cli
