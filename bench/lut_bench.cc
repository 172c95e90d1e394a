// ilot-bench lut: builds each shipped robot's reference LUT in a child process (wall time, peak
// RSS of the build), loads it (mmap + full checksum), and measures its accuracy against the FCL
// brute force on sampled cells (false-positive share; missing C-cells must be 0). The brute force
// doubles as the in-run baseline: its per-cell time, extrapolated to every cell, is what an
// exhaustive sweep would cost. One JSON line per robot.
//   ilot-bench lut [--quick] [--robots baxter-right,ur5e] [--threads N] [--samples N]
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <random>
#include <thread>

#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"
#include "ilot/lut/brute_force.h"
#include "ilot/lut/lut_file.h"
#include "ilot/lut/lut_request.h"
#include "ilot/util/cli.h"

namespace ilot {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

struct Case {
  std::string name;
  std::vector<std::string> tools;
};

double Seconds(Clock::time_point a) {
  return std::chrono::duration<double>(Clock::now() - a).count();
}

int RunLutBench(const cli::Args& args) {
  const bool quick = cli::HasFlag(args, "--quick");
  const absl::StatusOr<int> threads_flag =
      cli::FlagInt(args, "--threads",
                   static_cast<int>(std::max(1u, std::thread::hardware_concurrency())), 1, 1024);
  if (!threads_flag.ok()) return cli::UsageError("lut bench", threads_flag.status());
  const absl::StatusOr<int> samples_flag = cli::FlagInt(args, "--samples", quick ? 6 : 24, 1);
  if (!samples_flag.ok()) return cli::UsageError("lut bench", samples_flag.status());
  const int threads = *threads_flag;
  const int samples = *samples_flag;
  std::vector<Case> cases = {{"abb-irb910sc-2d", {}},
                             {"abb-irb910sc-3d", {"robots/tools/suction-gripper.yaml"}},
                             {"ur5e", {"robots/tools/suction-gripper.yaml"}},
                             {"baxter-right", {}}};
  if (auto only = cli::Flag(args, "--robots")) {
    const std::vector<std::string> keep = absl::StrSplit(*only, ',');
    std::erase_if(cases, [&](const Case& c) {
      return std::find(keep.begin(), keep.end(), c.name) == keep.end();
    });
  }
  const fs::path dir = fs::temp_directory_path() / ("ilot_bench_lut_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  int failures = 0;
  for (const Case& c : cases) {
    auto in = lut::ResolveInputs("robots/" + c.name + ".yaml", c.tools, "all", "");
    if (!in.ok()) {
      std::fprintf(stderr, "%s\n", std::string(in.status().message()).c_str());
      return 1;
    }
    if (quick) {  // half the resolution in each direction: 1/8 of the cells
      in->grid.cell_m *= 2;
      for (auto& d : in->grid.dims) d = (d + 1) / 2;
    }
    const std::string path = (dir / (c.name + ".lut")).string();
    std::fprintf(stderr, "[lut] %s: building %lld cells x %lld C-cells on %d threads...\n",
                 c.name.c_str(), static_cast<long long>(in->grid.Cells()),
                 static_cast<long long>(in->robot.CSpaceCells()), threads);
    // Build in a child so that its peak RSS is the build's alone.
    const auto t0 = Clock::now();
    const pid_t pid = ::fork();
    if (pid == 0) {
      lut::BuildOptions o;
      o.grid = in->grid;
      o.bodies = in->bodies;
      o.threads = threads;
      auto st = lut::BuildLut(in->robot, o, path);
      ::_exit(st.ok() ? 0 : 1);
    }
    int status = 0;
    rusage ru{};
    ::wait4(pid, &status, 0, &ru);
    const double build_s = Seconds(t0);
    if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
      std::fprintf(stderr, "[lut] %s: build failed\n", c.name.c_str());
      ++failures;
      continue;
    }
    const auto t1 = Clock::now();
    auto f = lut::LutFile::Open(path, lut::ContentHash(in->robot, in->grid, in->bodies));
    const double load_s = Seconds(t1);
    if (!f.ok()) {
      std::fprintf(stderr, "[lut] %s: %s\n", c.name.c_str(),
                   std::string(f.status().message()).c_str());
      ++failures;
      continue;
    }
    // Accuracy on cells the robot can reach (non-empty entries), seeded.
    const lut::BruteForce ref(in->robot, in->grid, in->bodies);
    std::mt19937_64 rng(2026);
    std::uniform_int_distribution<int64_t> pick(0, in->grid.Cells() - 1);
    lut::Accuracy acc;
    int tested = 0;
    double brute_s = 0;
    for (int attempt = 0; attempt < 100000 && tested < samples; ++attempt) {
      const int64_t cell = pick(rng);
      if (f->CellBytes(static_cast<uint64_t>(cell)) == 0) continue;
      const auto tb = Clock::now();
      const auto truth = ref.Colliding(cell);
      brute_s += Seconds(tb);
      lut::Compare(f->Runs(static_cast<uint64_t>(cell)), truth, acc);
      ++tested;
    }
    const double brute_est_s =
        tested > 0 ? brute_s / tested * static_cast<double>(f->header().nonempty_cells) : 0;
    std::printf(
        "{\"bench\":\"lut\",\"robot\":\"%s\",\"tools\":%d,\"quick\":%s,\"wcells\":%llu,\"ccells\":%"
        "llu,"
        "\"cspace_dims\":\"%s\",\"nonempty_cells\":%llu,\"runs\":%llu,\"build_s\":%.2f,\"threads\":"
        "%d,"
        "\"cpu_s\":%.2f,\"file_bytes\":%llu,\"load_s\":%.4f,\"peak_rss_bytes\":%lld,\"false_"
        "positive_share\":%.4f,"
        "\"missing_ccells\":%llu,\"accuracy_cells\":%d,\"bruteforce_est_s\":%.0f,"
        "\"speedup_vs_bruteforce\":%.0f,\"thesis_build_s\":%s}\n",
        c.name.c_str(), static_cast<int>(c.tools.size()), quick ? "true" : "false",
        static_cast<unsigned long long>(f->header().wcells),
        static_cast<unsigned long long>(f->header().ccells),
        absl::StrJoin(f->cspace_dims(), "x").c_str(),
        static_cast<unsigned long long>(f->header().nonempty_cells),
        static_cast<unsigned long long>(f->header().total_runs), build_s, threads,
        static_cast<double>(ru.ru_utime.tv_sec + ru.ru_stime.tv_sec) +
            1e-6 * static_cast<double>(ru.ru_utime.tv_usec + ru.ru_stime.tv_usec),
        static_cast<unsigned long long>(f->file_bytes()), load_s,
        static_cast<long long>(ru.ru_maxrss) * 1024, acc.FalsePositiveShare(),
        static_cast<unsigned long long>(acc.missing), tested, brute_est_s,
        build_s > 0 ? brute_est_s / build_s : 0,
        c.name == "baxter-right" && !quick ? "11400" : "null");
    std::fflush(stdout);
    if (acc.missing != 0) ++failures;
    fs::remove(path);
  }
  fs::remove_all(dir);
  return failures == 0 ? 0 : 1;
}

const cli::Registrar kReg{"lut", "LUT build time, size, memory, load time and accuracy per robot",
                          &RunLutBench};

}  // namespace
}  // namespace ilot
