// `ilotctl edt`: exact Euclidean distance transform of an N-D NumPy grid (ilot::edt).
//   ilotctl edt --in GRID.npy --out DIST.npy [--weights w1,w2,...] [--periodic 0,0,1,...]
//               [--threads N]
// GRID: uint8 or bool, nonzero = obstacle, C order, 1..6 dims. DIST: float32 distances in
// (weighted) cell units, 0 on obstacles. Periodic axes wrap (a revolute joint with a full turn).
#include <cstdio>
#include <string>

#include "ilot/edt/edt_npy.h"
#include "ilot/util/cli.h"

namespace {

int RunEdt(const ilot::cli::Args& args) {
  if (ilot::cli::HasFlag(args, "--help") || ilot::cli::HasFlag(args, "-h")) {
    std::fprintf(stderr,
                 "usage: ilotctl edt --in GRID.npy --out DIST.npy [--weights w1,w2,...] "
                 "[--periodic 0,0,1,...] [--threads N]\n"
                 "  GRID: uint8/bool .npy, nonzero = obstacle; DIST: float32 distances\n");
    return 0;
  }
  ilot::edt::NpyDistanceRequest req;
  req.in = ilot::cli::FlagOr(args, "--in", "");
  req.out = ilot::cli::FlagOr(args, "--out", "");
  req.weights = ilot::cli::FlagOr(args, "--weights", "");
  req.periodic = ilot::cli::FlagOr(args, "--periodic", "");
  if (req.in.empty() || req.out.empty()) {
    std::fprintf(stderr, "ilotctl edt: --in and --out are required (see ilotctl edt --help)\n");
    return 2;
  }
  const absl::StatusOr<int> threads = ilot::cli::FlagInt(args, "--threads", 0);
  if (!threads.ok()) return ilot::cli::UsageError("ilotctl edt", threads.status());
  req.options.threads = *threads;
  const absl::Status st = ilot::edt::DistanceNpyFile(req);
  if (!st.ok()) {
    std::fprintf(stderr, "ilotctl edt: %s\n", std::string(st.message()).c_str());
    return 1;
  }
  return 0;
}

const ilot::cli::Registrar kReg{"edt", "distance transform of a .npy grid (ilot::edt)", &RunEdt};

}  // namespace
