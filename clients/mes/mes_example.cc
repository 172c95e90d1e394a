// ilot-mes-example: what an MES integration does, end to end. Submits a mission of N
// pick-and-place cycles between two stations (an idempotency key makes a retried submit safe),
// follows its events through reconnects (after_sequence: none missed, none twice) and prints
// telemetry once a second until the mission ends. Exit 0 when it completed, 1 otherwise.
//   ilot-mes-example [--server 127.0.0.1:50067] --tls-dir DIR [--identity mes]
//                    [--pick pick] [--place place] [--cycles 2] [--priority 0] [--key KEY]
#include <atomic>
#include <cinttypes>
#include <cstdio>
#include <mutex>
#include <thread>

#include "ilot/mes/mes_client.h"
#include "ilot/rpc/client.h"
#include "ilot/rpc/ports.h"

int main(int argc, char** argv) {
  namespace v1 = ilot::v1;
  const ilot::cli::Args args(argv + 1, argv + argc);
  const std::string address = ilot::rpc::ports::ResolveAddress(
      ilot::cli::FlagOr(args, "--server", ilot::rpc::ports::kMission.listen()));
  auto cycles = ilot::cli::FlagInt(args, "--cycles", 2, 1, 100);
  if (!cycles.ok()) return ilot::cli::UsageError("ilot-mes-example", cycles.status());
  auto priority = ilot::cli::FlagInt(args, "--priority", 0, 0, 100);
  if (!priority.ok()) return ilot::cli::UsageError("ilot-mes-example", priority.status());
  auto channel = ilot::rpc::ChannelFromArgs(args, address, "mes");
  if (!channel.ok()) return ilot::cli::UsageError("ilot-mes-example", channel.status());
  ilot::mes::ClientOptions options;
  options.on_reconnect = [](const std::string& why) { std::fprintf(stderr, "%s\n", why.c_str()); };
  ilot::mes::MesClient mes(*channel, options);

  v1::SubmitMissionRequest req;
  for (int i = 0; i < *cycles; ++i) {
    v1::PickPlaceTask* t = req.add_tasks();
    t->mutable_pick()->set_station(ilot::cli::FlagOr(args, "--pick", "pick"));
    t->mutable_place()->set_station(ilot::cli::FlagOr(args, "--place", "place"));
  }
  req.set_priority(*priority);
  req.set_idempotency_key(ilot::cli::FlagOr(args, "--key", ""));
  req.set_description("ilot-mes-example");
  auto submitted = mes.Submit(req);
  if (!submitted.ok()) {
    std::fprintf(stderr, "submit: %s\n", std::string(submitted.status().message()).c_str());
    return 1;
  }
  const uint64_t id = submitted->mission().id();
  std::printf("mission %" PRIu64 " %s (key %s)\n", id,
              submitted->created() ? "submitted" : "already known",
              submitted->mission().idempotency_key().c_str());
  std::fflush(stdout);

  std::atomic<bool> stop{false};
  std::mutex out_mu;
  std::thread telemetry([&] {
    auto last = std::chrono::steady_clock::now() - std::chrono::seconds(1);
    (void)mes.FollowTelemetry(
        [&](const v1::CellTelemetry& t) {
          if (std::chrono::steady_clock::now() - last < std::chrono::seconds(1)) return true;
          last = std::chrono::steady_clock::now();
          std::lock_guard<std::mutex> lock(out_mu);
          std::printf("  telemetry: mission %" PRIu64
                      " task %u %s, override %.2f%s, people %u, "
                      "nearest %.2f m\n",
                      t.mission_id(), t.task(), t.phase().c_str(), t.speed_override(),
                      t.protective_stop() ? (" STOP " + t.stop_reason()).c_str() : "", t.people(),
                      t.min_separation_m());
          std::fflush(stdout);
          return true;
        },
        &stop);
  });
  v1::MissionState final_state = v1::MISSION_STATE_UNSPECIFIED;
  auto last = mes.FollowEvents(0, id, [&](const v1::MissionEvent& e) {
    std::lock_guard<std::mutex> lock(out_mu);
    std::printf("event %" PRIu64 ": %s task %u %s%s\n", e.header().sequence(),
                v1::MissionEventType_Name(e.type()).c_str(), e.task(),
                v1::MissionState_Name(e.state()).c_str(),
                e.detail().empty() ? "" : (" (" + e.detail() + ")").c_str());
    std::fflush(stdout);
    if (ilot::mes::IsFinal(e.state())) final_state = e.state();
    return !ilot::mes::IsFinal(e.state());
  });
  stop = true;
  telemetry.join();
  if (!last.ok()) {
    std::fprintf(stderr, "watch: %s\n", std::string(last.status().message()).c_str());
    return 1;
  }
  auto m = mes.Get(id);
  if (m.ok()) {
    for (int i = 0; i < m->tasks_size(); ++i) {
      std::printf("task %d: cycle %.2f s, attempts %u\n", i, m->tasks(i).cycle_time_s(),
                  m->tasks(i).attempts());
    }
  }
  std::printf("mission %" PRIu64 " %s; event stream reopened %d times, telemetry %d times\n", id,
              v1::MissionState_Name(final_state).c_str(), mes.event_reconnects(),
              mes.telemetry_reconnects());
  return final_state == v1::MISSION_STATE_COMPLETED ? 0 : 1;
}
