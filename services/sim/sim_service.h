// gRPC adapter of ilot-sim: runs a CellSimulator in simulated time paced to a util::Clock's
// monotonic time (times a realtime factor) on its own thread, fans every joint state and sensor
// frame out to the Sensors subscribers (SimService), and takes the robot controller's commands
// (ControllerService, served by controller()). Source timestamps are the clock's unix time at
// Start plus the simulated time. Conversions only; the simulator does the work.
//   auto svc = SimServiceImpl::Create(*CellSimulator::Create(scenario), 1.0, registry);
//   Server::Start(options, {svc->get(), &(*svc)->controller()}, registry);
//   (*svc)->Start();  ... serve ...  (*svc)->Close();
// Threading: the stepping thread and the RPCs share the simulator under one mutex; stepping
// holds it only while the simulator steps (rendering included), never while streaming.
#pragma once
#include <prometheus/counter.h>
#include <prometheus/registry.h>

#include <condition_variable>
#include <deque>
#include <list>
#include <memory>
#include <mutex>
#include <stop_token>
#include <thread>

#include "absl/status/statusor.h"
#include "ilot/scenario/cell_simulator.h"
#include "ilot/util/clock.h"
#include "ilot/v1/controller.grpc.pb.h"
#include "ilot/v1/sim.grpc.pb.h"

namespace ilot::simsvc {

class SimServiceImpl final : public v1::SimService::Service {
 public:
  /// `realtime_factor`: simulated seconds per second of `clock`; `clock` paces the simulation
  /// and stamps the messages (not owned, it must outlive this). @returns InvalidArgument for a
  /// null simulator or a realtime_factor that is not finite and > 0.
  static absl::StatusOr<std::unique_ptr<SimServiceImpl>> Create(
      std::unique_ptr<scenario::CellSimulator> sim, double realtime_factor,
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

  /// Messages a subscriber may have queued; newer ones are dropped (and counted) beyond this.
  static constexpr std::size_t kMaxQueued = 48;
  /// Simulation step: the joint-state period at 100 Hz.
  static constexpr std::int64_t kStepNs = 10'000'000;

 private:
  SimServiceImpl(std::unique_ptr<scenario::CellSimulator> sim, double realtime_factor,
                 prometheus::Registry& registry, const util::Clock& clock);
  struct Subscriber {
    std::deque<std::shared_ptr<const v1::SensorInput>> queue;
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
    grpc::Status GetState(grpc::ServerContext* ctx, const v1::GetControllerStateRequest* req,
                          v1::ControllerState* resp) override;

   private:
    SimServiceImpl& sim_;
  };

  void Run();
  void Fanout(std::vector<std::shared_ptr<const v1::SensorInput>> messages);
  v1::ControllerState StateLocked() const;  // sim_mu_ held

  std::mutex sim_mu_;  // guards sim_
  std::unique_ptr<scenario::CellSimulator> sim_;
  const double realtime_factor_;
  const util::Clock& clock_;
  Controller controller_{*this};
  std::int64_t epoch_unix_ns_ = 0;  // unix time of simulated t = 0

  std::mutex subs_mu_;  // guards subscribers_, stop_
  std::condition_variable subs_cv_;
  std::list<Subscriber*> subscribers_;
  bool stop_ = false;
  std::stop_source stop_source_;  // ends the stepping thread's sleep on the clock
  std::thread thread_;

  prometheus::Family<prometheus::Counter>& published_;
  prometheus::Counter& dropped_;
  prometheus::Counter& overruns_;
};

}  // namespace ilot::simsvc
