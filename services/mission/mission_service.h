// gRPC adapter of the mission service (mission.proto; logic in common/mission). It owns the
// SQLite store, runs the executor (mission/executor.h) on its own thread every 20 ms of the
// injected clock through a Cell made of planning (SetGoal), the controller (GetState: joints)
// and cspace (SetPart), and follows the safety monitor's Risk and Decisions streams and
// perception's People (rpc::StreamFollower, reconnecting) for the automatic hold and Telemetry.
// Without a risk sample for kSafetyStaleNs (or before the first) the executor sees a stop
// ("safety monitor: ..."): no mission moves the robot unwatched. Threading: handlers call the
// store (thread-safe); the stream callbacks only store the latest values under mu_; gRPC calls
// are never made under mu_.
#pragma once
#include <prometheus/counter.h>
#include <prometheus/gauge.h>
#include <prometheus/histogram.h>
#include <prometheus/registry.h>

#include <atomic>
#include <memory>
#include <mutex>
#include <stop_token>
#include <string>
#include <thread>

#include "ilot/mission/executor.h"
#include "ilot/mission/mission_store.h"
#include "ilot/robot/robot_model.h"
#include "ilot/rpc/latest_stream.h"
#include "ilot/rpc/security.h"
#include "ilot/rpc/stream_follower.h"
#include "ilot/scenario/scenario.h"
#include "ilot/util/clock.h"
#include "ilot/util/rate_limit.h"
#include "ilot/v1/controller.grpc.pb.h"
#include "ilot/v1/cspace.grpc.pb.h"
#include "ilot/v1/mission.grpc.pb.h"
#include "ilot/v1/perception.grpc.pb.h"
#include "ilot/v1/planning.grpc.pb.h"
#include "ilot/v1/safety.grpc.pb.h"

namespace ilot::missionsvc {

struct Endpoints {
  std::string planning, controller, cspace, safety, perception;
};

/// The executor's Cell on the real services (each call with a short deadline).
class GrpcCell final : public mission::Cell {
 public:
  GrpcCell(const Endpoints& e, const rpc::Credentials& credentials);
  absl::Status SetGoal(std::span<const double> q_planning) override;
  absl::StatusOr<std::vector<double>> Joints() override;
  absl::Status SetPart(const std::string& part, bool enabled) override;
  std::string Diagnosis() override;
  /// The last controller state read (empty before the first), and whether the last read worked.
  v1::ControllerState last_state(bool* connected) const;

 private:
  std::unique_ptr<v1::PlanningService::Stub> planning_;
  std::unique_ptr<v1::ControllerService::Stub> controller_;
  std::unique_ptr<v1::CSpaceService::Stub> cspace_;
  mutable std::mutex mu_;
  v1::ControllerState last_;  // mu_
  bool connected_ = false;    // mu_
};

class MissionServiceImpl final : public v1::MissionService::Service {
 public:
  /// The safety monitor's silence after which the executor sees a stop.
  static constexpr int64_t kSafetyStaleNs = 1'000'000'000;
  static constexpr int64_t kStepNs = 20'000'000;
  static constexpr int64_t kTelemetryNs = 100'000'000;

  /// `scenario` gives the stations and the robot (its joints and limits) requests are checked
  /// against; `planning_robot` the planning joints (InvalidArgument unless its joints are the
  /// scenario robot's). Opens (creating, migrating) the store at `db_path`.
  static absl::StatusOr<std::unique_ptr<MissionServiceImpl>> Create(
      scenario::Scenario scenario, const robot::RobotModel& planning_robot,
      const std::string& db_path, Endpoints endpoints, mission::ExecutorConfig config,
      std::shared_ptr<const rpc::Credentials> credentials, prometheus::Registry& registry,
      const util::Clock& clock = util::RealClock::Instance());
  ~MissionServiceImpl() override;

  /// Submissions a caller (its certificate CN or token name) may make: a token bucket each
  /// (default RateLimitConfig: 2/s, burst 20); beyond it Submit is RESOURCE_EXHAUSTED, counted
  /// as ilot_mission_submits_total{result="rate_limited"}. Call before Start.
  void SetSubmitRateLimit(const util::RateLimitConfig& config);
  /// Starts the subscriptions and the executor.
  void Start();
  /// Stops them and ends the streams (the store stays consistent whenever this happens).
  void Close();

  grpc::Status Submit(grpc::ServerContext* ctx, const v1::SubmitMissionRequest* req,
                      v1::SubmitMissionResponse* resp) override;
  grpc::Status Get(grpc::ServerContext* ctx, const v1::GetMissionRequest* req,
                   v1::Mission* resp) override;
  grpc::Status List(grpc::ServerContext* ctx, const v1::ListMissionsRequest* req,
                    v1::ListMissionsResponse* resp) override;
  grpc::Status Cancel(grpc::ServerContext* ctx, const v1::CancelMissionRequest* req,
                      v1::Mission* resp) override;
  grpc::Status Hold(grpc::ServerContext* ctx, const v1::HoldMissionRequest* req,
                    v1::Mission* resp) override;
  grpc::Status Resume(grpc::ServerContext* ctx, const v1::ResumeMissionRequest* req,
                      v1::Mission* resp) override;
  grpc::Status Watch(grpc::ServerContext* ctx, const v1::WatchMissionsRequest* req,
                     grpc::ServerWriter<v1::MissionEvent>* writer) override;
  grpc::Status Telemetry(grpc::ServerContext* ctx, const v1::TelemetryRequest* req,
                         grpc::ServerWriter<v1::CellTelemetry>* writer) override;

 private:
  MissionServiceImpl(scenario::Scenario scenario, robot::RobotModel planning_robot,
                     std::unique_ptr<mission::MissionStore> store, Endpoints endpoints,
                     mission::ExecutorConfig config,
                     std::shared_ptr<const rpc::Credentials> credentials,
                     prometheus::Registry& registry, const util::Clock& clock);
  void ExecutorLoop();
  void FeedSafety();
  void CountNewEvents();
  void PublishTelemetry(uint64_t sequence);

  scenario::Scenario scenario_;
  robot::RobotModel planning_robot_;  // resolves positions (inverse kinematics)
  std::unique_ptr<mission::MissionStore> store_;
  Endpoints endpoints_;
  std::shared_ptr<const rpc::Credentials> credentials_;
  const util::Clock& clock_;
  GrpcCell cell_;
  mission::Executor executor_;
  uint64_t counted_sequence_ = 0;  // executor thread: events counted in the metrics
  std::unique_ptr<util::KeyedRateLimiter> submit_limit_;

  mutable std::mutex mu_;
  v1::RiskSample risk_;      // mu_: the latest
  int64_t risk_at_ns_ = -1;  // mu_: when it arrived (monotonic); -1: never
  std::string stop_reason_;  // mu_: of the latest decision
  uint32_t people_ = 0;      // mu_
  std::atomic<bool> closed_{false};

  std::unique_ptr<rpc::StreamFollower<v1::RiskSample>> risk_follower_;
  std::unique_ptr<rpc::StreamFollower<v1::SafetyDecision>> decision_follower_;
  std::unique_ptr<rpc::StreamFollower<v1::PeopleUpdate>> people_follower_;
  rpc::LatestStream<v1::CellTelemetry> telemetry_;
  std::stop_source stop_;
  std::thread thread_;

  prometheus::Family<prometheus::Counter>& submits_;
  prometheus::Family<prometheus::Counter>& events_;
  prometheus::Histogram& cycle_time_;
  prometheus::Counter& executor_errors_;
  prometheus::Gauge& safety_connected_;
  prometheus::Gauge& active_;
};

}  // namespace ilot::missionsvc
