// gRPC adapter of the safety monitor (policy: common/risk/.../safety_monitor.h). It follows
// perception's GridUpdates and People, cspace's Subscribe and planning's Trajectories streams
// (rpc::StreamFollower: each on its own thread, reconnecting), polls perception's per-sensor
// liveness, and runs the control loop on the injected clock at the scenario's control rate (and at
// once on every grid update, so fresh human data waits for no tick): read
// the controller's joint state, Tick, command the controller (the speed override at every tick —
// the controller's heartbeat — and the protective stop on its edges), publish the Risk sample, and
// forward the joint state to planning. Trajectories are forwarded to the controller as they arrive,
// in full joint vectors. It is the only component that commands the controller. Threading: one
// mutex guards the monitor and the decision log; gRPC calls are never made under it.
#pragma once
#include <prometheus/counter.h>
#include <prometheus/gauge.h>
#include <prometheus/histogram.h>
#include <prometheus/registry.h>

#include <atomic>
#include <condition_variable>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <stop_token>
#include <string>
#include <thread>
#include <vector>

#include "ilot/risk/safety_monitor.h"
#include "ilot/rpc/latest_stream.h"
#include "ilot/rpc/security.h"
#include "ilot/rpc/stream_follower.h"
#include "ilot/scenario/safety_setup.h"
#include "ilot/scenario/scenario.h"
#include "ilot/util/clock.h"
#include "ilot/v1/controller.grpc.pb.h"
#include "ilot/v1/cspace.grpc.pb.h"
#include "ilot/v1/perception.grpc.pb.h"
#include "ilot/v1/planning.grpc.pb.h"
#include "ilot/v1/safety.grpc.pb.h"

namespace ilot::safetysvc {

struct Endpoints {
  std::string perception, cspace, planning, controller;
};

class SafetyServiceImpl final : public v1::SafetyMonitorService::Service {
 public:
  /// Decisions kept for Decisions subscribers (and GetState's history).
  static constexpr std::size_t kDecisionBacklog = 1000;
  /// Decisions a new Decisions subscriber receives first.
  static constexpr std::size_t kDecisionReplay = 100;

  /// `planning_robot`: the planning service's robot file, whose C-space joints its trajectories
  /// hold (the scenario's robot when it is the same file); InvalidArgument unless its joints are
  /// the scenario robot's. `clock` paces the control loop and times the decisions (not owned; it
  /// must outlive this).
  static absl::StatusOr<std::unique_ptr<SafetyServiceImpl>> Create(
      scenario::Scenario scenario, robot::RobotModel planning_robot, Endpoints endpoints,
      std::shared_ptr<const rpc::Credentials> credentials, prometheus::Registry& registry,
      const util::Clock& clock = util::RealClock::Instance());
  ~SafetyServiceImpl() override;

  /// Starts the subscriptions and the control loop.
  void Start();
  /// Stops them and ends the streams. The controller, no longer commanded, stops the robot.
  void Close();

  grpc::Status Decisions(grpc::ServerContext* ctx, const v1::SubscribeDecisionsRequest* req,
                         grpc::ServerWriter<v1::SafetyDecision>* writer) override;
  grpc::Status Risk(grpc::ServerContext* ctx, const v1::SubscribeRiskRequest* req,
                    grpc::ServerWriter<v1::RiskSample>* writer) override;
  grpc::Status GetState(grpc::ServerContext* ctx, const v1::GetSafetyStateRequest* req,
                        v1::SafetyState* resp) override;
  grpc::Status Reset(grpc::ServerContext* ctx, const v1::SafetyResetRequest* req,
                     v1::SafetyState* resp) override;

 private:
  SafetyServiceImpl(scenario::Scenario scenario, robot::RobotModel planning_robot,
                    scenario::MonitorSetup setup, Endpoints endpoints,
                    std::shared_ptr<const rpc::Credentials> credentials,
                    prometheus::Registry& registry, const util::Clock& clock);
  void ControlLoop();
  /// Makes the control loop tick now (new human data); mu_ held.
  void WakeControlLocked();
  /// Sensor liveness from perception's per-sensor source times, every 20 ms.
  void SensorLivenessLoop(v1::PerceptionService::Stub& perception);
  void OnGrid(const v1::GridDelta& d);
  void OnPeople(const v1::PeopleUpdate& u);
  void OnTrajectory(const v1::Trajectory& t);
  /// Counts and logs an input the monitor refused; mu_ held.
  void RejectLocked(const char* input, const absl::Status& st);
  /// The decision as a stream message; mu_ held.
  v1::SafetyDecision ToProtoLocked(const risk::Decision& d) const;
  void FillStateLocked(v1::SafetyState* s) const;
  void Command(const risk::Decision& d);
  void UpdateMetrics(const risk::Decision& d);

  scenario::Scenario scenario_;
  robot::RobotModel planning_robot_;
  scenario::MonitorSetup setup_;
  Endpoints endpoints_;
  std::shared_ptr<const rpc::Credentials> credentials_;
  const util::Clock& clock_;
  Eigen::Isometry3d X_0W_;
  std::unique_ptr<v1::ControllerService::Stub> controller_;
  std::unique_ptr<v1::PlanningService::Stub> planning_;

  mutable std::mutex mu_;
  std::condition_variable decisions_cv_;
  std::unique_ptr<risk::SafetyMonitor> monitor_;       // mu_
  std::deque<v1::SafetyDecision> decisions_;           // mu_: the logged decisions, newest last
  uint64_t rejected_ = 0, forwarded_ = 0, ticks_ = 0;  // mu_
  uint64_t logged_ = 0;                                // mu_: decisions logged since start
  bool controller_connected_ = false;                  // mu_
  bool stopped_ = false;              // the protective stop as last commanded (control thread only)
  bool closed_ = false;               // mu_
  std::stop_source* wake_ = nullptr;  // mu_: the control loop's current sleep, if sleeping
  bool wake_pending_ = false;         // mu_: a wake that came while it was not sleeping
  std::unique_ptr<rpc::StreamFollower<v1::GridDelta>> grid_follower_;
  std::unique_ptr<rpc::StreamFollower<v1::PeopleUpdate>> people_follower_;
  std::unique_ptr<rpc::StreamFollower<v1::CSpaceUpdate>> cspace_follower_;
  std::unique_ptr<rpc::StreamFollower<v1::Trajectory>> trajectory_follower_;
  rpc::LatestStream<v1::RiskSample> risk_;

  std::stop_source stop_;
  std::vector<std::thread> threads_;

  prometheus::Family<prometheus::Gauge>& separation_;
  prometheus::Family<prometheus::Gauge>& risk_k_;
  prometheus::Family<prometheus::Gauge>& risk_s_;
  prometheus::Family<prometheus::Gauge>& risk_p_;
  prometheus::Family<prometheus::Gauge>& input_age_;
  prometheus::Gauge& override_;
  prometheus::Family<prometheus::Counter>& stops_;
  prometheus::Family<prometheus::Counter>& rejected_inputs_;
  prometheus::Histogram& latency_;
};

}  // namespace ilot::safetysvc
