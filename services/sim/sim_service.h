// gRPC adapter of ilot-sim: runs a CellSimulator in simulated time paced to a util::Clock's
// monotonic time (times a realtime factor) on its own thread, fans every joint state and sensor
// frame out to the Sensors subscribers (SimService), and takes the robot controller's commands
// (ControllerService, served by controller()). Source timestamps are the clock's unix time at
// Start plus the simulated time. Conversions only; the simulator does the work.
// Fail-safe: with a supervisor deadline (SimServiceOptions), the robot is held (the simulator's
// supervisor stop) until the first controller command and whenever the last one is older than
// the deadline on `clock`; the semantics are in proto/ilot/v1/controller.proto.
//   auto svc = SimServiceImpl::Create(*CellSimulator::Create(scenario), {}, registry);
//   Server::Start(options, {svc->get(), &(*svc)->controller()}, registry);
//   (*svc)->Start();  ... serve ...  (*svc)->Close();
// Threading: the stepping thread and the RPCs share the simulator under one mutex; stepping
// holds it only while the simulator steps (rendering included), never while streaming.
#pragma once
#include <prometheus/counter.h>
#include <prometheus/histogram.h>
#include <prometheus/registry.h>

#include <condition_variable>
#include <deque>
#include <list>
#include <memory>
#include <mutex>
#include <stop_token>
#include <string>
#include <thread>

#include "absl/status/statusor.h"
#include "ilot/scenario/cell_simulator.h"
#include "ilot/util/clock.h"
#include "ilot/v1/controller.grpc.pb.h"
#include "ilot/v1/sim.grpc.pb.h"

namespace ilot::simsvc {

struct SimServiceOptions {
  /// Simulated seconds per second of the clock; finite and > 0.
  double realtime_factor = 1.0;
  /// The supervisor's deadline on the clock (ns): no controller command for longer holds the
  /// robot. 0 disables supervision (standalone demos and tests only); otherwise in
  /// [1 ms, kMaxSupervisorDeadlineNs].
  std::int64_t supervisor_deadline_ns = 100'000'000;
  static constexpr std::int64_t kMaxSupervisorDeadlineNs = 60'000'000'000;
};

class SimServiceImpl final : public v1::SimService::Service {
 public:
  /// `clock` paces the simulation, stamps the messages and times the supervisor's deadline (not
  /// owned, it must outlive this). @returns InvalidArgument for a null simulator or options out
  /// of range (named).
  static absl::StatusOr<std::unique_ptr<SimServiceImpl>> Create(
      std::unique_ptr<scenario::CellSimulator> sim, SimServiceOptions options,
      prometheus::Registry& registry, const util::Clock& clock = util::RealClock::Instance());
  ~SimServiceImpl() override;

  /// Starts the simulated clock (and the stepping thread).
  void Start();
  /// Stops the clock and ends the Sensors streams.
  void Close();

  /// The simulated robot controller (register it on the same server).
  v1::ControllerService::Service& controller() { return controller_; }

  grpc::Status Sensors(grpc::ServerContext* ctx, const v1::SubscribeRequest* req,
                       grpc::ServerWriter<v1::SensorInput>* writer) override;
  grpc::Status GetTruth(grpc::ServerContext* ctx, const v1::GetTruthRequest* req,
                        v1::TruthSnapshot* resp) override;
  grpc::Status InjectFault(grpc::ServerContext* ctx, const v1::InjectFaultRequest* req,
                           v1::InjectFaultResponse* resp) override;

  /// Messages a subscriber may have queued; newer ones are dropped (and counted) beyond this.
  static constexpr std::size_t kMaxQueued = 48;
  /// Simulation step: the joint-state period at 100 Hz.
  static constexpr std::int64_t kStepNs = 10'000'000;
  /// A command's source time may be at most this far ahead of the controller's time base.
  static constexpr std::int64_t kMaxSourceAheadNs = 1'000'000'000;
  /// Longest sensor silence InjectFault accepts (simulated s).
  static constexpr double kMaxSilenceS = 3600.0;

 private:
  SimServiceImpl(std::unique_ptr<scenario::CellSimulator> sim, SimServiceOptions options,
                 prometheus::Registry& registry, const util::Clock& clock);
  struct Subscriber {
    std::deque<std::unique_ptr<v1::SensorInput>> queue;  // its own copies: headers are per stream
  };
  /// ControllerService on the simulator of its SimServiceImpl.
  class Controller final : public v1::ControllerService::Service {
   public:
    explicit Controller(SimServiceImpl& sim) : sim_(sim) {}
    grpc::Status SetTrajectory(grpc::ServerContext* ctx, const v1::JointTrajectory* req,
                               v1::SetTrajectoryResponse* resp) override;
    grpc::Status SetSpeedOverride(grpc::ServerContext* ctx, const v1::SpeedOverrideRequest* req,
                                  v1::ControllerState* resp) override;
    grpc::Status ProtectiveStop(grpc::ServerContext* ctx, const v1::ProtectiveStopRequest* req,
                                v1::ControllerState* resp) override;
    grpc::Status Heartbeat(grpc::ServerContext* ctx, const v1::HeartbeatRequest* req,
                           v1::ControllerState* resp) override;
    grpc::Status GetState(grpc::ServerContext* ctx, const v1::GetControllerStateRequest* req,
                          v1::ControllerState* resp) override;

   private:
    SimServiceImpl& sim_;
  };

  void Run();
  /// Queues the messages for every subscriber: the first takes them, the others get copies.
  void Fanout(std::vector<std::unique_ptr<v1::SensorInput>> messages);
  // All below with sim_mu_ held.
  v1::ControllerState StateLocked() const;
  /// The controller's time base now (source-time unix ns): the simulated time the clock has
  /// reached, between steps too.
  std::int64_t SourceNowLocked() const;
  /// Latches the supervisor stop when the last command is older than the deadline.
  void CheckSupervisorLocked();
  /// A command was applied: refreshes the deadline and clears a latched supervisor stop.
  void CommandLocked(const char* what);
  /// Validates a command's source time against the time base; sets `receive_ns`.
  absl::Status CheckSourceTimeLocked(std::int64_t source_ns, std::int64_t* receive_ns) const;
  /// Records the applied command's source and receive times (and the latency histogram).
  void RecordLatencyLocked(std::int64_t source_ns, std::int64_t receive_ns);

  std::mutex sim_mu_;  // guards sim_ and everything of the controller below
  std::unique_ptr<scenario::CellSimulator> sim_;
  const double realtime_factor_;
  const std::int64_t supervisor_deadline_ns_;
  const util::Clock& clock_;
  Controller controller_{*this};
  std::int64_t epoch_unix_ns_ = 0;  // unix time of simulated t = 0
  bool started_ = false;
  std::int64_t pace_wall0_ = 0, pace_sim0_ = 0;  // pacing origin: clock ns <-> simulated ns
  bool have_command_ = false;
  std::int64_t last_command_mono_ns_ = 0;
  std::string supervisor_reason_;  // why the supervisor stop is engaged ("" when it is not)
  std::int64_t last_source_ns_ = 0, last_receive_ns_ = 0;

  std::mutex subs_mu_;  // guards subscribers_, stop_
  std::condition_variable subs_cv_;
  std::list<Subscriber*> subscribers_;
  bool stop_ = false;
  std::stop_source stop_source_;  // ends the stepping thread's sleep on the clock
  std::thread thread_;

  prometheus::Family<prometheus::Counter>& published_;
  prometheus::Counter& dropped_;
  prometheus::Counter& overruns_;
  prometheus::Counter& supervisor_timeouts_;
  prometheus::Histogram& command_latency_;
};

}  // namespace ilot::simsvc
