// gRPC adapter of the planning service: C-space updates (subscribed from cspace) and goal/state
// calls -> replan::Replanner -> Trajectory stream. The planning itself lives in common/replan.
//
// Threads and locking: the subscription thread only reads and expands C-space updates; one
// replan thread owns the Replanner. mu_ guards the inputs (newest maps, goal, state, pending
// work) and the status. It is held only to hand inputs over and to publish, never while the
// maps are recomputed or a path is planned, so GetStatus, SetGoal and SetRobotState answer
// during a replan. Every new piece of work (a C-space update, a goal, the first robot state)
// bumps work_seq_; a running replan whose inputs are older stops (planning::StopCondition,
// PlanStatus::kStopped, not published, counted in ilot_planning_outcomes_total) and the replan
// thread starts over on the newest inputs. A replan that comes right after a stopped one is not
// stopped by newer C-space updates (only by a new goal or Close): replans slower than the
// update period (exact-checked connections, 20-70 ms on Baxter) would otherwise never be
// published, and the safety monitor stops a robot whose trajectory goes stale.
//
// The cspace service is checked at every connection (GetInfo) before its stream is used: its
// robot must be planning's robot (by name), its C-space dims planning's C-space dims (per axis),
// and its LUT content hash well formed (64 hex digits) and, when `expected_lut_hash` is given,
// equal to it. A cspace service that differs is not used: GetStatus gives the reason
// (cspace_error), the health listener is told NOT_SERVING, and the check is repeated every 2 s
// (the cspace service may be restarted with the right LUT), SERVING again once it passes.
//
// Exact checks (issue 14): with FollowGrid, planning also follows perception's GridUpdates (the
// semantic grid, as cspace's projection labels: free / obstacle / human). Once it has a grid
// snapshot and a robot state with every joint (RobotState.all_positions_rad_or_m, which the
// safety monitor forwards), a start or goal whose C-cell is a C-obstacle but whose exact
// configuration is clear is joined to the free C-space by exact-checked segments
// (replan::ReplanOptions::near) instead of being refused or only approached. The robot's own
// shadow (cells the arm hides from every camera, unknown, hence C-obstacles) otherwise keeps the
// C-cells next to the arm blocked, and with them the last C-cell before a station. The exact
// check does not see a grasped part (cspace's SetPart changes the LUT only): the connections
// are a few centimetres, at reduced speed, and the part's own C-space is the grid's.
#pragma once
#include <prometheus/counter.h>
#include <prometheus/histogram.h>
#include <prometheus/registry.h>

#include <atomic>
#include <condition_variable>
#include <functional>
#include <mutex>
#include <optional>
#include <thread>

#include "ilot/grid/workspace_grid.h"
#include "ilot/planning/exact_check.h"
#include "ilot/replan/replanner.h"
#include "ilot/rpc/grid_follower.h"
#include "ilot/rpc/latest_stream.h"
#include "ilot/rpc/security.h"
#include "ilot/util/clock.h"
#include "ilot/v1/cspace.grpc.pb.h"
#include "ilot/v1/planning.grpc.pb.h"

namespace ilot::planningsvc {

/// How far past its limits a measured joint (SetRobotState) may be, as a fraction of the
/// joint's range (encoders overshoot a little; beyond is a fault: INVALID_ARGUMENT).
inline constexpr double kStateLimitMargin = 0.05;
/// Largest |x|, |y|, |z| of a Cartesian goal (m); beyond, or not finite: INVALID_ARGUMENT.
inline constexpr double kMaxGoalDistanceM = 100;

/// The wire form of a replan outcome (one value per planning::PlanStatus, never UNSPECIFIED).
v1::PlanStatus ToProto(planning::PlanStatus status);

class PlanningServiceImpl final : public v1::PlanningService::Service {
 public:
  /// `credentials` open the channel to the cspace service at `cspace_address`;
  /// `expected_lut_hash` (hex, optional: "") is the LUT content hash that service must serve.
  PlanningServiceImpl(robot::RobotModel robot, replan::Replanner replanner,
                      std::string cspace_address,
                      std::shared_ptr<const rpc::Credentials> credentials,
                      prometheus::Registry& registry,
                      const util::Clock& clock = util::RealClock::Instance(),
                      std::string expected_lut_hash = "");
  ~PlanningServiceImpl() override;  ///< stops the C-space subscription and the replan thread

  grpc::Status SetGoal(grpc::ServerContext* ctx, const v1::SetGoalRequest* req,
                       v1::SetGoalResponse* resp) override;
  grpc::Status SetRobotState(grpc::ServerContext* ctx, const v1::RobotState* req,
                             v1::SetRobotStateResponse* resp) override;
  grpc::Status Trajectories(grpc::ServerContext* ctx, const v1::SubscribeTrajectoriesRequest* req,
                            grpc::ServerWriter<v1::Trajectory>* writer) override;
  grpc::Status GetStatus(grpc::ServerContext* ctx, const v1::GetPlanningStatusRequest* req,
                         v1::PlanningStatus* resp) override;
  void Close();

  /// Calls `listener(serving)` now and whenever the verdict on the cspace service changes
  /// (false: it serves another robot, C-space or LUT). Called with the service's lock held: the
  /// listener must not call back into this service (rpc::Server::SetServing is fine).
  void SetHealthListener(std::function<void(bool serving)> listener);

  /// Why the cspace service's info makes it unusable for `robot` ("" when it is usable).
  static std::string CheckCSpaceInfo(const robot::RobotModel& robot, const v1::CSpaceInfo& info,
                                     const std::string& expected_lut_hash);

  /// Follows the GridUpdates stream of the PerceptionService on `channel` (`address` for the
  /// logs) for the exact checks (see the header comment); reconnects with backoff.
  void FollowGrid(std::shared_ptr<grpc::Channel> channel, const std::string& address);
  /// Applies one grid delta (FollowGrid's callback, and tests): a snapshot replaces the grid, a
  /// delta must be on the snapshot's grid (rpc::CheckedFromProto, cspace::ProjectionCells). An
  /// invalid delta is refused whole (InvalidArgument naming the field, counted in
  /// ilot_planning_rejected_grid_deltas_total) and changes nothing.
  absl::Status OfferGrid(const v1::GridDelta& delta);

  /// Test hook: called on the replan thread, without mu_, just before each replan starts.
  void SetBeforeReplanHookForTest(std::function<void()> hook);
  /// Feeds a C-space state as the subscription thread does (tests without a cspace service).
  void OfferCSpaceForTest(std::vector<uint8_t> obstacle, std::vector<uint8_t> human,
                          uint64_t cspace_sequence);

 private:
  void SubscribeLoop();
  /// Records the verdict on the cspace service ("" = usable), logs and tells the listener when
  /// it changes; mu_ held.
  void SetCSpaceErrorLocked(const std::string& error);
  /// A fresh context for the next call to the cspace service (Close cancels it), or nullptr
  /// once closed.
  grpc::ClientContext* NewCSpaceContext();
  /// The replan thread: waits for work, takes the inputs under mu_, updates the maps and
  /// replans without mu_, publishes.
  void ReplanLoop();
  /// Hands a new C-space state to the replan thread; mu_ held.
  void OfferCSpaceLocked(std::vector<uint8_t>& obstacle, std::vector<uint8_t>& human,
                         const v1::StreamHeader& source, uint64_t cspace_sequence);
  /// Queues a replan on the current inputs and stops a running one; mu_ held.
  void RequestReplanLocked();

  robot::RobotModel robot_;
  std::string cspace_address_;
  const std::string expected_lut_hash_;
  std::shared_ptr<const rpc::Credentials> credentials_;
  const util::Clock& clock_;
  std::mutex mu_;
  std::condition_variable cv_;       ///< reconnect wait of the subscription thread
  std::condition_variable work_cv_;  ///< wakes the replan thread
  replan::Replanner replanner_;      ///< replan thread only
  planning::ExactChecker exact_;     ///< replan thread only (after robot_: it refers to it)
  // Inputs and status, guarded by mu_.
  std::optional<Eigen::VectorXd> goal_, state_;
  std::vector<double> state_all_;  ///< every joint (RobotState.all_positions_rad_or_m), or empty
  std::optional<grid::WorkspaceGrid>
      ws_grid_;                     ///< perception's grid (FollowGrid), once a snapshot came
  std::vector<uint8_t> ws_labels_;  ///< cspace::Label per cell of ws_grid_
  bool pending_ws_ = false;         ///< ws_labels_ changed since the replan thread took them
  std::vector<uint8_t> pending_obstacle_, pending_human_;  ///< newest C-space, not yet in maps
  bool pending_maps_ = false, pending_reset_ = false, pending_replan_ = false;
  v1::StreamHeader pending_source_;
  uint64_t pending_cspace_seq_ = 0;
  uint64_t cspace_updates_ = 0, seq_ = 0;
  v1::PlanStatus last_status_ = v1::PLAN_STATUS_UNSPECIFIED;
  std::string cspace_error_;  ///< why the cspace service is not used ("" when it is)
  std::function<void(bool)> health_listener_;
  std::function<void()> before_replan_hook_;
  /// Bumped under mu_ by every new piece of work; a replan started at another value stops.
  std::atomic<uint64_t> work_seq_{0};
  std::atomic<uint64_t> goal_seq_{0};  ///< bumped by every SetGoal (stops any replan)
  rpc::LatestStream<v1::Trajectory> trajectories_;
  std::atomic<bool> closed_{false};
  std::atomic<bool> connected_{false};
  std::unique_ptr<grpc::ClientContext> sub_ctx_;
  std::thread sub_thread_;
  std::thread replan_thread_;
  prometheus::Histogram& replan_ms_;
  prometheus::Family<prometheus::Counter>& outcomes_;
  prometheus::Family<prometheus::Counter>& rejected_;
  prometheus::Family<prometheus::Counter>& rejected_grid_;
  std::unique_ptr<rpc::StreamFollower<v1::GridDelta>> grid_follower_;
};

}  // namespace ilot::planningsvc
