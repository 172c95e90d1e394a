// ilotctl mission submit|list|get|watch|cancel|hold|resume: the mission service
// (proto/ilot/v1/mission.proto) for ops, as the MES would use it. Tables by default, --json for
// scripts (one JSON object per line: the response, or each event of a watch). Every command takes
// --server ADDR|NAME (default: mission of the port table) and the TLS flags (role ops).
//   ilotctl mission submit --pick left_bin --place right_bin [--cycles 3] [--priority 50]
//                          [--key K] [--description TEXT] [--deadline-s S]
//   ilotctl mission submit --tasks a:b,b:a          (pick:place pairs of station names)
//   ilotctl mission list [--state queued,running,...] [--page-size N] [--all]
//   ilotctl mission get ID | cancel ID [--reason R] | hold ID [--reason R] | resume ID
//   ilotctl mission watch [--id ID] [--after SEQ] [--count N] [--until-done]
// Exit codes: 0 done, 1 the server failed or refused (its gRPC code and message on stderr; a
// watch --until-done whose mission ends ABORTED or CANCELLED), 2 a bad command line.
#include <algorithm>
#include <cstdio>

#include "absl/strings/ascii.h"
#include "absl/strings/str_split.h"
#include "ilot/rpc/client.h"
#include "ilot/rpc/ports.h"
#include "ilot/util/cli.h"
#include "ilot/util/clock.h"
#include "ilot/v1/mission.grpc.pb.h"
#include "watch_util.h"

namespace ilot {
namespace {

constexpr char kUsage[] =
    "usage: ilotctl mission submit (--pick STATION --place STATION [--cycles N] | --tasks "
    "PICK:PLACE,...) [--priority P] [--key K] [--description TEXT] [--deadline-s S]\n"
    "       ilotctl mission list [--state STATE,...] [--page-size N] [--all]\n"
    "       ilotctl mission get|resume ID\n"
    "       ilotctl mission cancel|hold ID [--reason TEXT]\n"
    "       ilotctl mission watch [--id ID] [--after SEQ] [--count N] [--until-done]\n"
    "  common: [--server ADDR|NAME] [--json] [--timeout-ms N] [--identity NAME] [TLS flags]";
constexpr char kProgram[] = "ilotctl mission";

std::string StateName(v1::MissionState s) {
  std::string n = v1::MissionState_Name(s);
  if (n.rfind("MISSION_STATE_", 0) == 0) n = n.substr(14);
  return n;
}
std::string EventName(v1::MissionEventType t) {
  std::string n = v1::MissionEventType_Name(t);
  if (n.rfind("MISSION_EVENT_TYPE_", 0) == 0) n = n.substr(19);
  return n;
}
std::string TargetText(const v1::Target& t, const std::string& station) {
  if (!station.empty()) return station;
  if (t.has_station()) return t.station();
  if (t.has_position_m()) {
    char buf[96];
    std::snprintf(buf, sizeof buf, "xyz(%.3f,%.3f,%.3f)", t.position_m().x(), t.position_m().y(),
                  t.position_m().z());
    return buf;
  }
  return "joints";
}
bool IsFinal(v1::MissionState s) {
  return s == v1::MISSION_STATE_COMPLETED || s == v1::MISSION_STATE_ABORTED ||
         s == v1::MISSION_STATE_CANCELLED;
}

void PrintMissionRow(const v1::Mission& m) {
  std::size_t done = 0;
  for (const auto& t : m.tasks()) done += t.done() ? 1 : 0;
  std::printf("%-6llu %-10s %4d %5zu/%-5d %-8d %s\n", static_cast<unsigned long long>(m.id()),
              StateName(m.state()).c_str(), m.priority(), done, m.tasks_size(), m.current_task(),
              (m.reason().empty() ? m.description() : m.reason()).c_str());
}
void PrintMissionHeader() {
  std::printf("%-6s %-10s %4s %11s %-8s %s\n", "ID", "STATE", "PRIO", "DONE/TASKS", "CURRENT",
              "REASON/DESCRIPTION");
}
void PrintMission(const v1::Mission& m) {
  std::printf("mission %llu: %s%s%s\n", static_cast<unsigned long long>(m.id()),
              StateName(m.state()).c_str(), m.reason().empty() ? "" : " (",
              m.reason().empty() ? "" : (m.reason() + ")").c_str());
  std::printf("  priority %d, key '%s', by '%s', description '%s', current task %u\n", m.priority(),
              m.idempotency_key().c_str(), m.submitted_by().c_str(), m.description().c_str(),
              m.current_task());
  std::printf("  %-4s %-16s %-16s %-5s %8s %9s\n", "TASK", "PICK", "PLACE", "DONE", "ATTEMPTS",
              "CYCLE_S");
  for (int i = 0; i < m.tasks_size(); ++i) {
    const v1::TaskStatus& t = m.tasks(i);
    std::printf("  %-4d %-16s %-16s %-5s %8u %9.2f\n", i,
                TargetText(t.task().pick(), t.pick_station()).c_str(),
                TargetText(t.task().place(), t.place_station()).c_str(), t.done() ? "yes" : "no",
                t.attempts(), t.cycle_time_s());
  }
}

absl::StatusOr<uint64_t> MissionId(const cli::Args& rest) {
  const cli::Args pos = cli::Positionals(rest, {"--json", "--all", "--until-done", "--insecure"});
  if (pos.size() != 1) return absl::InvalidArgumentError("expected one mission ID");
  auto id = cli::ParseInt(pos[0], "mission ID", 1);
  if (!id.ok()) return id.status();
  return static_cast<uint64_t>(*id);
}

absl::StatusOr<v1::SubmitMissionRequest> SubmitRequest(const cli::Args& args) {
  v1::SubmitMissionRequest req;
  const auto pick = cli::Flag(args, "--pick");
  const auto place = cli::Flag(args, "--place");
  const auto tasks = cli::Flag(args, "--tasks");
  if (tasks && (pick || place)) {
    return absl::InvalidArgumentError("--tasks: not with --pick / --place");
  }
  if (tasks) {
    for (const std::string& pair : std::vector<std::string>(absl::StrSplit(*tasks, ','))) {
      const std::vector<std::string> pp = absl::StrSplit(pair, ':');
      if (pp.size() != 2 || pp[0].empty() || pp[1].empty()) {
        return absl::InvalidArgumentError("--tasks '" + pair +
                                          "': expected PICK:PLACE station names");
      }
      v1::PickPlaceTask* t = req.add_tasks();
      t->mutable_pick()->set_station(pp[0]);
      t->mutable_place()->set_station(pp[1]);
    }
  } else {
    if (!pick || !place || pick->empty() || place->empty()) {
      return absl::InvalidArgumentError("--pick and --place (station names) or --tasks needed");
    }
    auto cycles = cli::FlagInt(args, "--cycles", 1, 1, 100);
    if (!cycles.ok()) return cycles.status();
    for (int i = 0; i < *cycles; ++i) {
      v1::PickPlaceTask* t = req.add_tasks();
      t->mutable_pick()->set_station(*pick);
      t->mutable_place()->set_station(*place);
    }
  }
  auto priority = cli::FlagInt(args, "--priority", 50, 0, 100);
  if (!priority.ok()) return priority.status();
  req.set_priority(*priority);
  auto deadline_s = cli::FlagDouble(args, "--deadline-s", 0);
  if (!deadline_s.ok()) return deadline_s.status();
  if (*deadline_s < 0) return absl::InvalidArgumentError("--deadline-s: >= 0 (0: none)");
  if (*deadline_s > 0) {
    req.set_deadline_unix_ns(util::RealClock::Instance().UnixNs() +
                             static_cast<int64_t>(*deadline_s * 1e9));
  }
  req.set_idempotency_key(cli::FlagOr(args, "--key", ""));
  req.set_description(cli::FlagOr(args, "--description", "ilotctl"));
  return req;
}

absl::StatusOr<std::vector<v1::MissionState>> States(const cli::Args& args) {
  std::vector<v1::MissionState> out;
  const auto flag = cli::Flag(args, "--state");
  if (!flag) return out;
  for (const std::string& name :
       std::vector<std::string>(absl::StrSplit(*flag, ',', absl::SkipEmpty()))) {
    v1::MissionState s;
    if (!v1::MissionState_Parse("MISSION_STATE_" + absl::AsciiStrToUpper(name), &s) ||
        s == v1::MISSION_STATE_UNSPECIFIED) {
      return absl::InvalidArgumentError(
          "--state '" + name +
          "': expected queued, running, held, completed, aborted or cancelled");
    }
    out.push_back(s);
  }
  return out;
}

int RunMission(const cli::Args& args) {
  if (args.empty() || args[0] == "--help") {
    std::fprintf(args.empty() ? stderr : stdout, "%s\n", kUsage);
    return args.empty() ? 2 : 0;
  }
  // The sub-command is the first positional argument (flags may come before it).
  const cli::Args pos = cli::Positionals(args, {"--json", "--all", "--until-done", "--insecure"});
  if (pos.empty()) return cli::UsageError(kProgram, absl::InvalidArgumentError(kUsage));
  const std::string sub = pos[0];
  cli::Args rest = args;
  rest.erase(std::find(rest.begin(), rest.end(), sub));
  const bool json = cli::HasFlag(rest, "--json");
  const absl::StatusOr<int> timeout_ms = cli::FlagInt(rest, "--timeout-ms", 5000, 1, 600000);
  if (!timeout_ms.ok()) return cli::UsageError(kProgram, timeout_ms.status());
  const std::string server = rpc::ports::ResolveAddress(
      cli::FlagOr(rest, "--server", std::string(rpc::ports::kMission.name)));
  const char* const known[] = {"submit", "list", "get", "watch", "cancel", "hold", "resume"};
  if (std::find(std::begin(known), std::end(known), sub) == std::end(known)) {
    return cli::UsageError(
        kProgram, absl::InvalidArgumentError("unknown sub-command '" + sub + "'\n" + kUsage));
  }
  // Arguments first: a bad command line never reaches the server.
  v1::SubmitMissionRequest submit;
  std::vector<v1::MissionState> states;
  uint64_t id = 0;
  if (sub == "submit") {
    auto r = SubmitRequest(rest);
    if (!r.ok()) return cli::UsageError(kProgram, r.status());
    submit = *std::move(r);
  } else if (sub == "list") {
    auto s = States(rest);
    if (!s.ok()) return cli::UsageError(kProgram, s.status());
    states = *std::move(s);
  } else if (sub != "watch") {
    auto i = MissionId(rest);
    if (!i.ok()) return cli::UsageError(kProgram, i.status());
    id = *i;
  }
  auto made = rpc::ChannelFromArgs(rest, server, "ops");
  if (!made.ok()) return cli::UsageError(kProgram, made.status());
  auto stub = v1::MissionService::NewStub(*made);
  const std::string what = std::string(kProgram) + " " + sub;
  auto deadline = [&](grpc::ClientContext& ctx) {
    rpc::SetDeadline(ctx, std::chrono::milliseconds(*timeout_ms));
  };

  if (sub == "submit") {
    grpc::ClientContext ctx;
    deadline(ctx);
    v1::SubmitMissionResponse resp;
    const grpc::Status st = stub->Submit(&ctx, submit, &resp);
    if (!st.ok()) return ctl::RpcFailure(what, server, st);
    if (json) {
      std::printf("%s\n", ctl::Json(resp).c_str());
    } else {
      std::printf("%s mission %llu (%d tasks, %s)\n", resp.created() ? "submitted" : "known key:",
                  static_cast<unsigned long long>(resp.mission().id()), resp.mission().tasks_size(),
                  StateName(resp.mission().state()).c_str());
    }
    return 0;
  }
  if (sub == "list") {
    auto page = cli::FlagInt(rest, "--page-size", 50, 1, 500);
    if (!page.ok()) return cli::UsageError(kProgram, page.status());
    const bool all = cli::HasFlag(rest, "--all");
    v1::ListMissionsRequest req;
    for (v1::MissionState s : states) req.add_states(s);
    req.set_page_size(static_cast<uint32_t>(*page));
    bool first = true;
    while (true) {
      grpc::ClientContext ctx;
      deadline(ctx);
      v1::ListMissionsResponse resp;
      const grpc::Status st = stub->List(&ctx, req, &resp);
      if (!st.ok()) return ctl::RpcFailure(what, server, st);
      if (json) {
        std::printf("%s\n", ctl::Json(resp).c_str());
      } else {
        if (first) PrintMissionHeader();
        for (const v1::Mission& m : resp.missions()) PrintMissionRow(m);
      }
      first = false;
      if (!all || resp.next_page_token().empty()) break;
      req.set_page_token(resp.next_page_token());
    }
    return 0;
  }
  if (sub == "watch") {
    v1::WatchMissionsRequest req;
    auto after = cli::FlagInt(rest, "--after", 0, 0);
    auto mid = cli::FlagInt(rest, "--id", 0, 0);
    auto count = cli::FlagInt(rest, "--count", 0, 0);
    if (!after.ok() || !mid.ok() || !count.ok()) {
      return cli::UsageError(kProgram, !after.ok() ? after.status()
                                       : !mid.ok() ? mid.status()
                                                   : count.status());
    }
    const bool until_done = cli::HasFlag(rest, "--until-done");
    if (until_done && *mid == 0) {
      return cli::UsageError(kProgram, absl::InvalidArgumentError("--until-done needs --id"));
    }
    req.set_after_sequence(static_cast<uint64_t>(*after));
    req.set_mission_id(static_cast<uint64_t>(*mid));
    grpc::ClientContext ctx;  // no deadline: a watch lasts until its end, --count or Ctrl-C
    ctl::WatchGuard guard(&ctx);
    auto reader = stub->Watch(&ctx, req);
    if (!json) {
      std::printf("%-8s %-7s %-12s %-10s %4s %8s  %s\n", "SEQ", "MISSION", "EVENT", "STATE", "TASK",
                  "CYCLE_S", "DETAIL");
    }
    v1::MissionEvent e;
    int seen = 0;
    v1::MissionState last = v1::MISSION_STATE_UNSPECIFIED;
    while (reader->Read(&e)) {
      if (json) {
        std::printf("%s\n", ctl::Json(e).c_str());
      } else {
        std::printf("%-8llu %-7llu %-12s %-10s %4u %8.2f  %s\n",
                    static_cast<unsigned long long>(e.header().sequence()),
                    static_cast<unsigned long long>(e.mission_id()), EventName(e.type()).c_str(),
                    StateName(e.state()).c_str(), e.task(), e.cycle_time_s(), e.detail().c_str());
      }
      std::fflush(stdout);
      last = e.state();
      if ((*count > 0 && ++seen >= *count) || (until_done && IsFinal(e.state()))) {
        ctx.TryCancel();
        break;
      }
    }
    const grpc::Status st = reader->Finish();
    if (until_done && IsFinal(last)) return last == v1::MISSION_STATE_COMPLETED ? 0 : 1;
    if (guard.interrupted() || (*count > 0 && seen >= *count)) return 0;
    return ctl::RpcFailure(
        what, server,
        st.ok() ? grpc::Status(grpc::StatusCode::UNAVAILABLE, "the stream ended") : st);
  }
  // get / cancel / hold / resume: one mission back.
  grpc::ClientContext ctx;
  deadline(ctx);
  v1::Mission m;
  grpc::Status st;
  if (sub == "get") {
    v1::GetMissionRequest req;
    req.set_id(id);
    st = stub->Get(&ctx, req, &m);
  } else if (sub == "cancel") {
    v1::CancelMissionRequest req;
    req.set_id(id);
    req.set_reason(cli::FlagOr(rest, "--reason", "cancelled with ilotctl"));
    st = stub->Cancel(&ctx, req, &m);
  } else if (sub == "hold") {
    v1::HoldMissionRequest req;
    req.set_id(id);
    req.set_reason(cli::FlagOr(rest, "--reason", "held with ilotctl"));
    st = stub->Hold(&ctx, req, &m);
  } else {
    v1::ResumeMissionRequest req;
    req.set_id(id);
    st = stub->Resume(&ctx, req, &m);
  }
  if (!st.ok()) return ctl::RpcFailure(what, server, st);
  if (json) {
    std::printf("%s\n", ctl::Json(m).c_str());
  } else {
    PrintMission(m);
  }
  return 0;
}

const cli::Registrar kReg{"mission", "missions: submit, list, get, watch, cancel, hold, resume",
                          &RunMission};

}  // namespace
}  // namespace ilot
