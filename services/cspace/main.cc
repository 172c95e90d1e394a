// cspace: memory-maps a LUT (plus optional part LUTs) and projects workspace deltas into C-space.
// --perception ADDR makes it subscribe to that perception service's GridUpdates stream itself
// (as its own identity, over the same transport security as its server) and project every delta
// like Project does, reconnecting with a backoff; Project stays open beside it.
// --scenario FILE takes the cell's human_only zones as keep-out cells: C-obstacles whatever
// perception sees there (scenario::KeepOutCells, CSpaceProjection::SetKeepOut); the scenario's
// robot base frame is taken as the LUT's.
//   cspace --lut FILE [--part NAME=FILE[:on]]... [--scenario FILE] [--perception ADDR]
//          [--listen 127.0.0.1:50062] [--metrics-listen ADDR]
#include "absl/strings/str_split.h"
#include "cspace_service.h"
#include "ilot/rpc/client.h"
#include "ilot/rpc/server.h"
#include "ilot/scenario/safety_setup.h"

int main(int argc, char** argv) {
  ilot::rpc::BlockTerminationSignals();
  const ilot::cli::Args args(argv + 1, argv + argc);
  const auto lut_path = ilot::cli::Flag(args, "--lut");
  if (!lut_path) {
    std::fprintf(stderr,
                 "usage: cspace --lut FILE [--part NAME=FILE[:on]]... [--scenario FILE] "
                 "[--perception ADDR] [--listen ADDR]\n");
    return 2;
  }
  auto fail = [](const absl::Status& st) {
    std::fprintf(stderr, "cspace: %s\n", std::string(st.message()).c_str());
    return 1;
  };
  auto file = ilot::lut::LutFile::Open(*lut_path);
  if (!file.ok()) return fail(file.status());
  const std::string robot = file->header().robot, hash = file->content_hash_hex();
  auto source = ilot::cspace::RunSource::FromFile(*std::move(file));
  if (!source.ok()) return fail(source.status());
  auto projection = ilot::cspace::CSpaceProjection::Create(
      std::make_shared<ilot::cspace::RunSource>(*std::move(source)));
  if (!projection.ok()) return fail(projection.status());
  if (const auto scenario_path = ilot::cli::Flag(args, "--scenario")) {
    auto scenario = ilot::scenario::Scenario::Load(*scenario_path);
    if (!scenario.ok()) return fail(scenario.status());
    const std::vector<uint32_t> keep_out =
        ilot::scenario::KeepOutCells(*scenario, projection->grid());
    if (auto st = projection->SetKeepOut(keep_out); !st.ok()) return fail(st);
    ilot::rpc::Log("cspace", "INFO",
                   "keep-out: " + std::to_string(keep_out.size()) + " cells of human_only zones");
  }
  std::map<std::string, int> parts;
  for (size_t i = 0; i + 1 < args.size(); ++i) {
    if (args[i] != "--part") continue;
    const std::vector<std::string> kv = absl::StrSplit(args[i + 1], absl::MaxSplits('=', 1));
    if (kv.size() != 2) return fail(absl::InvalidArgumentError("--part expects NAME=FILE[:on]"));
    std::string path = kv[1];
    const bool on = path.size() > 3 && path.substr(path.size() - 3) == ":on";
    if (on) path.resize(path.size() - 3);
    auto part = ilot::cspace::RunSource::Open(path);
    if (!part.ok()) return fail(part.status());
    auto id = projection->AddPart(std::make_shared<ilot::cspace::RunSource>(*std::move(part)), on);
    if (!id.ok()) return fail(id.status());
    parts[kv[0]] = *id;
  }
  const std::optional<std::string> perception = ilot::cli::Flag(args, "--perception");
  if (perception && perception->empty()) {
    return ilot::cli::UsageError(
        "cspace", absl::InvalidArgumentError("--perception: expects an address HOST:PORT"));
  }
  const auto options = ilot::rpc::ServerOptions::FromArgs(ilot::rpc::ports::kCSpace, args);
  if (!options.status.ok()) return fail(options.status);
  auto registry = std::make_shared<prometheus::Registry>();
  ilot::cspacesvc::CSpaceServiceImpl service(*std::move(projection), robot, hash, parts, *registry);
  auto server = ilot::rpc::Server::Start(options, {&service}, registry);
  if (!server.ok()) return fail(server.status());
  if (perception) {
    service.FollowGrid(ilot::rpc::MakeChannel(*perception, *options.credentials), *perception);
  }
  ilot::rpc::WaitForTerminationSignal();
  service.Close();
  (*server)->Shutdown();
  return 0;
}
