// Sub-command registry and flag helpers shared by the command-line tools (ilotctl, ilot-bench).
// Each command lives in its own .cc file and registers itself:
//   static const ilot::cli::Registrar kReg{"lut", "build, inspect and query LUTs", &RunLut};
// `main` then calls ilot::cli::Dispatch("ilotctl", argc, argv).
#pragma once
#include <optional>
#include <string>
#include <vector>

namespace ilot::cli {

using Args = std::vector<std::string>;
using CommandMain = int (*)(const Args& args);

struct Command {
  std::string name;
  std::string help;
  CommandMain run;
};

std::vector<Command>& Registry();

struct Registrar {
  Registrar(std::string name, std::string help, CommandMain run);
};

/// Runs the command named by argv[1] with the remaining arguments; lists commands otherwise.
int Dispatch(const char* program, int argc, char** argv);

/// True when `args` contains `flag` (e.g. "--quick").
bool HasFlag(const Args& args, const std::string& flag);
/// Value of `--name=value` or `--name value`, if present.
std::optional<std::string> Flag(const Args& args, const std::string& name);
/// Value of a flag, or `fallback`.
std::string FlagOr(const Args& args, const std::string& name, const std::string& fallback);
/// Positional arguments (those not starting with "--" and not a flag's value). Flags that
/// take no value must be listed in `switches`.
Args Positionals(const Args& args, const std::vector<std::string>& switches = {});

}  // namespace ilot::cli
