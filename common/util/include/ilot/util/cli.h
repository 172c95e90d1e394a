// Sub-command registry and flag helpers shared by the command-line tools (ilotctl, ilot-bench).
// Each command lives in its own .cc file and registers itself:
//   static const ilot::cli::Registrar kReg{"lut", "build, inspect and query LUTs", &RunLut};
// `main` then calls ilot::cli::Dispatch("ilotctl", argc, argv).
// Numbers on the command line are parsed one way, with an error naming the flag:
//   absl::StatusOr<double> delta = ilot::cli::FlagDouble(args, "--delta", 2.0);
//   if (!delta.ok()) return ilot::cli::UsageError("planning", delta.status());   // exit 2
#pragma once
#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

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

/// The whole of `text` as a finite decimal number ("1.5", "-2", "1e-3"). InvalidArgument naming
/// `what` (e.g. "--delta") for empty text, trailing junk ("2x"), NaN or infinity.
absl::StatusOr<double> ParseDouble(const std::string& text, const std::string& what);
/// The whole of `text` as a decimal integer in [min, max]. InvalidArgument naming `what` for
/// empty text, a fraction, trailing junk or a value out of range.
absl::StatusOr<int64_t> ParseInt(const std::string& text, const std::string& what,
                                 int64_t min = std::numeric_limits<int64_t>::min(),
                                 int64_t max = std::numeric_limits<int64_t>::max());

/// A flag parsed with ParseDouble, `fallback` when the flag is absent.
absl::StatusOr<double> FlagDouble(const Args& args, const std::string& name, double fallback);
/// A flag parsed with ParseInt in [min, max], `fallback` when the flag is absent.
absl::StatusOr<int> FlagInt(const Args& args, const std::string& name, int fallback,
                            int min = std::numeric_limits<int>::min(),
                            int max = std::numeric_limits<int>::max());

/// Prints "<program>: <message>" to stderr and returns 2, the exit code for a bad command line.
int UsageError(const std::string& program, const absl::Status& status);

}  // namespace ilot::cli
