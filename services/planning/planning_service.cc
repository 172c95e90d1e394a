#include "planning_service.h"

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cmath>
#include <numeric>
#include <utility>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "ilot/cspace/cspace_projection.h"
#include "ilot/cspace/cspace_runs.h"
#include "ilot/cspace/label_policy.h"
#include "ilot/robot/inverse_kinematics.h"
#include "ilot/rpc/client.h"
#include "ilot/rpc/grid_convert.h"
#include "ilot/rpc/grid_follower.h"
#include "ilot/rpc/server.h"

namespace ilot::planningsvc {
namespace {

// Both C-grids of an update (sized by the caller), or an error: the update is then unusable.
absl::Status DecodeUpdate(const v1::CSpaceUpdate& u, std::vector<uint8_t>& obstacle,
                          std::vector<uint8_t>& human) {
  auto runs = [](const google::protobuf::RepeatedField<uint32_t>& r) {
    return std::span<const uint32_t>(r.data(), static_cast<size_t>(r.size()));
  };
  if (auto st = cspace::DecodeRuns(runs(u.obstacle_runs()), obstacle); !st.ok())
    return absl::InvalidArgumentError(absl::StrCat("obstacle_runs: ", st.message()));
  if (auto st = cspace::DecodeRuns(runs(u.human_runs()), human); !st.ok())
    return absl::InvalidArgumentError(absl::StrCat("human_runs: ", st.message()));
  return absl::OkStatus();
}

}  // namespace

v1::PlanStatus ToProto(planning::PlanStatus status) {
  switch (status) {
    case planning::PlanStatus::kSuccess:
      return v1::PLAN_STATUS_SUCCESS;
    case planning::PlanStatus::kInvalidInput:
      return v1::PLAN_STATUS_INVALID_INPUT;
    case planning::PlanStatus::kStartInCollision:
      return v1::PLAN_STATUS_START_IN_COLLISION;
    case planning::PlanStatus::kGoalInCollision:
      return v1::PLAN_STATUS_GOAL_IN_COLLISION;
    case planning::PlanStatus::kGoalUnreachable:
      return v1::PLAN_STATUS_GOAL_UNREACHABLE;
    case planning::PlanStatus::kTimeout:
      return v1::PLAN_STATUS_TIMEOUT;
    case planning::PlanStatus::kStopped:
      return v1::PLAN_STATUS_STOPPED;
  }
  return v1::PLAN_STATUS_UNSPECIFIED;  // not reached: the switch names every status
}

PlanningServiceImpl::PlanningServiceImpl(robot::RobotModel robot, replan::Replanner replanner,
                                         std::string cspace_address,
                                         std::shared_ptr<const rpc::Credentials> credentials,
                                         prometheus::Registry& registry, const util::Clock& clock,
                                         std::string expected_lut_hash)
    : robot_(std::move(robot)),
      cspace_address_(std::move(cspace_address)),
      expected_lut_hash_(std::move(expected_lut_hash)),
      credentials_(std::move(credentials)),
      clock_(clock),
      replanner_(std::move(replanner)),
      exact_(robot_),
      replan_ms_(
          prometheus::BuildHistogram()
              .Name("ilot_planning_replan_ms")
              .Help("Maps + plan + fusion + timing per C-space update (ms)")
              .Register(registry)
              .Add({}, prometheus::Histogram::BucketBoundaries{1, 2, 5, 10, 20, 50, 100, 200})),
      outcomes_(prometheus::BuildCounter()
                    .Name("ilot_planning_outcomes_total")
                    .Help("Replans by outcome")
                    .Register(registry)),
      rejected_(prometheus::BuildCounter()
                    .Name("ilot_planning_rejected_cspace_updates_total")
                    .Help("C-space updates ignored, by reason (runs: malformed run-length grids)")
                    .Register(registry)),
      rejected_grid_(prometheus::BuildCounter()
                         .Name("ilot_planning_rejected_grid_deltas_total")
                         .Help("Perception grid deltas refused, by reason (grid, cell, label)")
                         .Register(registry)) {
  replan_thread_ = std::thread([this] { ReplanLoop(); });
  sub_thread_ = std::thread([this] { SubscribeLoop(); });
}

PlanningServiceImpl::~PlanningServiceImpl() { Close(); }

void PlanningServiceImpl::Close() {
  if (closed_.exchange(true)) return;
  if (grid_follower_) grid_follower_->Close();
  trajectories_.Close();
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (sub_ctx_) sub_ctx_->TryCancel();
    ++work_seq_;  // stops a running replan
    cv_.notify_all();
    work_cv_.notify_all();
  }
  if (sub_thread_.joinable()) sub_thread_.join();
  if (replan_thread_.joinable()) replan_thread_.join();
}

void PlanningServiceImpl::SetBeforeReplanHookForTest(std::function<void()> hook) {
  std::lock_guard<std::mutex> lock(mu_);
  before_replan_hook_ = std::move(hook);
}

void PlanningServiceImpl::OfferCSpaceForTest(std::vector<uint8_t> obstacle,
                                             std::vector<uint8_t> human, uint64_t cspace_sequence) {
  std::lock_guard<std::mutex> lock(mu_);
  OfferCSpaceLocked(obstacle, human, v1::StreamHeader{}, cspace_sequence);
}

void PlanningServiceImpl::OfferCSpaceLocked(std::vector<uint8_t>& obstacle,
                                            std::vector<uint8_t>& human,
                                            const v1::StreamHeader& source,
                                            uint64_t cspace_sequence) {
  pending_obstacle_.swap(obstacle);
  pending_human_.swap(human);
  pending_source_ = source;
  pending_cspace_seq_ = cspace_sequence;
  pending_maps_ = true;
  ++cspace_updates_;
  RequestReplanLocked();
}

void PlanningServiceImpl::RequestReplanLocked() {
  pending_replan_ = true;
  ++work_seq_;
  work_cv_.notify_one();
}

void PlanningServiceImpl::FollowGrid(std::shared_ptr<grpc::Channel> channel,
                                     const std::string& address) {
  grid_follower_ = rpc::FollowGridUpdates("planning", std::move(channel), address,
                                          [this](const v1::GridDelta& delta) {
                                            (void)OfferGrid(delta);  // refused: counted, logged
                                          });
}

absl::Status PlanningServiceImpl::OfferGrid(const v1::GridDelta& delta) {
  auto reject = [&](const char* reason, const std::string& msg) {
    rejected_grid_.Add({{"reason", reason}}).Increment();
    rpc::Log("planning", "WARN", "rejected grid delta: " + msg);
    return absl::InvalidArgumentError(msg);
  };
  std::lock_guard<std::mutex> lock(mu_);
  std::optional<grid::WorkspaceGrid> spec = ws_grid_;
  if (delta.has_grid()) {
    auto g = rpc::CheckedFromProto(delta.grid());
    if (!g.ok()) return reject("grid", std::string(g.status().message()));
    if (!delta.snapshot() && ws_grid_ && !(*g == *ws_grid_))
      return reject("grid", "grid: a delta's grid differs from its snapshot's");
    spec = *g;
  }
  if (!spec) return reject("grid", "grid: the first message must be a snapshot with its grid");
  if (!delta.snapshot() && !ws_grid_)
    return reject("grid", "snapshot: a delta came before any snapshot");
  auto cells = cspace::ProjectionCells(
      std::span<const uint32_t>(delta.cells().data(), static_cast<size_t>(delta.cells_size())),
      delta.labels(), spec->Cells());
  if (!cells.ok()) return reject("cells", std::string(cells.status().message()));
  if (delta.snapshot())
    ws_labels_.assign(static_cast<size_t>(spec->Cells()),
                      static_cast<uint8_t>(cspace::Label::kFree));
  for (const cspace::LabelledCell& c : *cells)
    ws_labels_[static_cast<size_t>(c.cell)] = static_cast<uint8_t>(c.label);
  ws_grid_ = spec;
  pending_ws_ = true;
  return absl::OkStatus();
}

std::string PlanningServiceImpl::CheckCSpaceInfo(const robot::RobotModel& robot,
                                                 const v1::CSpaceInfo& info,
                                                 const std::string& expected_lut_hash) {
  if (info.robot() != robot.name()) {
    return absl::StrCat("the cspace service's LUT is for robot '", info.robot(),
                        "', planning plans for '", robot.name(), "'");
  }
  const std::vector<int> dims = robot.CSpaceDims();
  const std::vector<uint32_t> theirs(info.dims().begin(), info.dims().end());
  bool same = theirs.size() == dims.size();
  for (size_t a = 0; same && a < dims.size(); ++a)
    same = theirs[a] == static_cast<uint32_t>(dims[a]);
  if (!same) {
    return absl::StrCat("the cspace service's C-space dims [", absl::StrJoin(theirs, ","),
                        "] differ from the robot's [", absl::StrJoin(dims, ","), "]");
  }
  const std::string& hash = info.lut_content_hash();
  const bool hex = hash.size() == 64 && std::all_of(hash.begin(), hash.end(), [](char c) {
                     return std::isxdigit(static_cast<unsigned char>(c)) != 0;
                   });
  if (!hex) {
    return absl::StrCat("the cspace service's LUT content hash '", hash, "' is not 64 hex digits");
  }
  if (!expected_lut_hash.empty() && !absl::EqualsIgnoreCase(hash, expected_lut_hash)) {
    return absl::StrCat("the cspace service serves LUT ", hash, ", planning expects ",
                        expected_lut_hash, " (--lut-hash)");
  }
  return "";
}

void PlanningServiceImpl::SetHealthListener(std::function<void(bool serving)> listener) {
  std::lock_guard<std::mutex> lock(mu_);
  health_listener_ = std::move(listener);
  if (health_listener_) health_listener_(cspace_error_.empty());
}

void PlanningServiceImpl::SetCSpaceErrorLocked(const std::string& error) {
  if (error == cspace_error_) return;
  cspace_error_ = error;
  if (error.empty()) {
    rpc::Log("planning", "INFO", "the cspace service at " + cspace_address_ + " is usable again");
  } else {
    rpc::Log("planning", "ERROR",
             "not using the cspace service at " + cspace_address_ + ": " + error +
                 " (health NOT_SERVING)");
  }
  if (health_listener_) health_listener_(error.empty());
}

grpc::ClientContext* PlanningServiceImpl::NewCSpaceContext() {
  std::lock_guard<std::mutex> lock(mu_);
  if (closed_.load()) return nullptr;
  sub_ctx_ = std::make_unique<grpc::ClientContext>();
  return sub_ctx_.get();
}

void PlanningServiceImpl::SubscribeLoop() {
  auto stub = v1::CSpaceService::NewStub(rpc::MakeChannel(cspace_address_, *credentials_));
  const size_t cells = static_cast<size_t>(robot_.CSpaceCells());
  const std::vector<int> dims = robot_.CSpaceDims();
  std::vector<uint8_t> obstacle(cells), human(cells);
  auto wait = [&](std::chrono::milliseconds d) {
    std::unique_lock<std::mutex> lock(mu_);
    cv_.wait_for(lock, d, [&] { return closed_.load(); });
  };
  while (!closed_.load()) {
    // Is the cspace service there one planning may use?
    grpc::ClientContext* info_ctx = NewCSpaceContext();
    if (info_ctx == nullptr) break;
    rpc::SetDeadline(*info_ctx, std::chrono::seconds(5));
    info_ctx->set_wait_for_ready(false);
    v1::CSpaceInfo info;
    const grpc::Status info_st = stub->GetInfo(info_ctx, {}, &info);
    if (closed_.load()) break;
    if (!info_st.ok()) {
      rpc::Log("planning", "WARN",
               "cspace GetInfo failed (" + info_st.error_message() + "): retrying");
      wait(std::chrono::milliseconds(500));
      continue;
    }
    const std::string error = CheckCSpaceInfo(robot_, info, expected_lut_hash_);
    {
      std::lock_guard<std::mutex> lock(mu_);
      SetCSpaceErrorLocked(error);
    }
    if (!error.empty()) {
      wait(std::chrono::milliseconds(2000));
      continue;
    }
    grpc::ClientContext* ctx = NewCSpaceContext();
    if (ctx == nullptr) break;
    auto reader = stub->Subscribe(ctx, {});
    v1::CSpaceUpdate u;
    while (reader->Read(&u)) {
      bool same = u.dims_size() == static_cast<int>(dims.size());
      for (int a = 0; same && a < u.dims_size(); ++a)
        same = u.dims(a) == static_cast<uint32_t>(dims[static_cast<size_t>(a)]);
      if (!same) {  // the service changed under us: stop and check it again
        std::lock_guard<std::mutex> lock(mu_);
        SetCSpaceErrorLocked("a C-space update's dims differ from the robot's C-space dims");
        ctx->TryCancel();
        break;
      }
      connected_.store(true);
      obstacle.resize(cells);
      human.resize(cells);
      if (auto st = DecodeUpdate(u, obstacle, human); !st.ok()) {
        rejected_.Add({{"reason", "runs"}}).Increment();
        rpc::Log("planning", "ERROR",
                 "C-space update " + std::to_string(u.header().sequence()) +
                     " ignored: " + std::string(st.message()));
        continue;
      }
      std::lock_guard<std::mutex> lock(mu_);
      OfferCSpaceLocked(obstacle, human, u.source(), u.header().sequence());
    }
    connected_.store(false);
    const auto st = reader->Finish();
    if (closed_.load()) break;
    rpc::Log("planning", "WARN", "C-space stream ended (" + st.error_message() + "): reconnecting");
    wait(std::chrono::milliseconds(500));
  }
}

void PlanningServiceImpl::ReplanLoop() {
  std::vector<uint8_t> obstacle, human, ws_labels;
  v1::StreamHeader last_source;
  uint64_t cspace_seq = 0;
  bool have_maps = false, have_ws = false, ws_fresh = false;
  bool after_stop = false;  // the previous replan was stopped: this one is not, by C-space
  std::optional<grid::WorkspaceGrid> ws_spec;  // of ws_labels
  while (true) {
    bool maps = false, reset = false;
    std::optional<Eigen::VectorXd> goal, state;
    std::vector<double> state_all;
    std::optional<grid::WorkspaceGrid> ws_grid;
    uint64_t work = 0, goal_at = 0;
    std::function<void()> hook;
    {
      std::unique_lock<std::mutex> lock(mu_);
      work_cv_.wait(lock, [&] { return closed_.load() || pending_maps_ || pending_replan_; });
      if (closed_.load()) return;
      maps = pending_maps_;
      if (maps) {
        obstacle.swap(pending_obstacle_);
        human.swap(pending_human_);
        last_source = pending_source_;
        cspace_seq = pending_cspace_seq_;
      }
      reset = pending_reset_;
      pending_maps_ = pending_reset_ = pending_replan_ = false;
      goal = goal_;
      state = state_;
      state_all = state_all_;
      if (pending_ws_) {
        ws_labels = ws_labels_;
        ws_grid = ws_grid_;
        pending_ws_ = false;
      }
      work = work_seq_.load();
      goal_at = goal_seq_.load();
      hook = before_replan_hook_;
    }
    // Without mu_ from here on: the maps, the plan, the timing.
    if (maps) {
      if (auto st = replanner_.Update(obstacle, human); !st.ok()) {
        rpc::Log("planning", "ERROR", std::string(st.message()));
        continue;
      }
      have_maps = true;
    }
    if (reset) replanner_.Reset();
    if (ws_grid) {
      ws_spec = *ws_grid;
      ws_fresh = true;  // the checker takes the cells when a replan needs them
    }
    if (!goal || !state || !have_maps) continue;
    // The exact checks need the real wrist: without every joint's value they are not made.
    // The checker takes the newest cells only when an end is blocked (a few ms on Baxter).
    bool exact = false;
    if (ws_spec && !state_all.empty() && replanner_.EndsBlocked(*state, *goal)) {
      if (ws_fresh) {
        if (auto st = exact_.SetCells(*ws_spec, ws_labels); st.ok()) {
          have_ws = true;
        } else {
          rpc::Log("planning", "ERROR", "exact checks: " + std::string(st.message()));
        }
        ws_fresh = false;
      }
      exact = have_ws && exact_.SetWrist(state_all).ok();
    }
    if (hook) hook();
    const replan::ReplanResult r =
        replanner_.Replan(*state, *goal, planning::StopCondition([this, work, goal_at, after_stop] {
          return closed_.load() || goal_seq_.load(std::memory_order_relaxed) != goal_at ||
                 (!after_stop && work_seq_.load(std::memory_order_relaxed) != work);
        }),
                          exact ? &exact_ : nullptr);
    after_stop = r.status == planning::PlanStatus::kStopped;
    if (r.status == planning::PlanStatus::kStopped) {
      // Newer inputs are pending: the loop replans on them at once (and lets that one finish).
      outcomes_.Add({{"status", std::string(planning::PlanStatusName(r.status))}}).Increment();
      continue;
    }
    v1::Trajectory t;
    t.mutable_header()->set_source_time_unix_ns(last_source.source_time_unix_ns());
    t.mutable_header()->set_publish_time_unix_ns(clock_.UnixNs());
    t.set_cspace_sequence(cspace_seq);
    t.set_status(ToProto(r.status));
    t.set_reason(r.reason);
    for (size_t i = 0; i < r.trajectory.waypoints.size(); ++i) {
      const auto& w = r.trajectory.waypoints[i];
      auto* p = t.add_waypoints();
      for (int a = 0; a < w.q.size(); ++a) p->add_q(w.q[a]);
      for (int a = 0; a < w.qdot.size(); ++a) p->add_qdot(w.qdot[a]);
      p->set_t_s(w.t);
      p->set_clearance_cells(i < r.clearance.size() ? r.clearance[i] : 0.0);
    }
    t.set_fused(r.fused);
    t.set_maps_ms(r.maps_ms);
    t.set_plan_ms(r.plan_ms);
    t.set_total_ms(r.total_ms);
    replan_ms_.Observe(r.total_ms);
    outcomes_.Add({{"status", std::string(planning::PlanStatusName(r.status))}}).Increment();
    std::lock_guard<std::mutex> lock(mu_);
    t.mutable_header()->set_sequence(++seq_);
    last_status_ = t.status();
    trajectories_.Publish(t);
  }
}

grpc::Status PlanningServiceImpl::SetGoal(grpc::ServerContext*, const v1::SetGoalRequest* req,
                                          v1::SetGoalResponse* resp) {
  const int n = robot_.planning_dofs();
  Eigen::VectorXd goal(n);
  if (req->has_joints()) {
    if (req->joints().values_size() != n) {
      return {grpc::StatusCode::INVALID_ARGUMENT,
              absl::StrCat("goal needs ", n, " joint values, got ", req->joints().values_size())};
    }
    for (int i = 0; i < n; ++i) {
      const double v = req->joints().values(i);
      const auto& j = robot_.joints()[static_cast<size_t>(i)];
      if (!std::isfinite(v) || v < j.min || v > j.max) {
        return {grpc::StatusCode::INVALID_ARGUMENT,
                absl::StrCat("goal joint ", j.name, " = ", v, " is outside its limits")};
      }
      goal[i] = v;
    }
  } else if (req->has_position_m()) {
    const auto& p = req->position_m();
    const double xyz[3] = {p.x(), p.y(), p.z()};
    for (int a = 0; a < 3; ++a) {
      if (!std::isfinite(xyz[a]) || std::abs(xyz[a]) > kMaxGoalDistanceM) {
        return {grpc::StatusCode::INVALID_ARGUMENT,
                absl::StrCat("goal position_m.", std::string(1, static_cast<char>('x' + a)), " = ",
                             xyz[a], " is not a finite value within +-", kMaxGoalDistanceM, " m")};
      }
    }
    std::vector<double> seed;
    {
      std::lock_guard<std::mutex> lock(mu_);
      if (state_) seed.assign(state_->data(), state_->data() + n);
    }
    auto q = robot::SolvePositionIk(robot_, {p.x(), p.y(), p.z()}, seed);
    if (!q.ok()) return rpc::ToGrpc(q.status());
    for (int i = 0; i < n; ++i) goal[i] = (*q)[static_cast<size_t>(i)];
  } else {
    return {grpc::StatusCode::INVALID_ARGUMENT, "goal: give joints or position_m"};
  }
  std::lock_guard<std::mutex> lock(mu_);
  goal_ = goal;
  ++goal_seq_;
  pending_reset_ = true;  // a new goal starts without fusion
  for (int i = 0; i < n; ++i) resp->add_goal(goal[i]);
  RequestReplanLocked();
  return grpc::Status::OK;
}

grpc::Status PlanningServiceImpl::SetRobotState(grpc::ServerContext*, const v1::RobotState* req,
                                                v1::SetRobotStateResponse*) {
  const int n = robot_.planning_dofs();
  if (req->positions_size() != n) {
    return {grpc::StatusCode::INVALID_ARGUMENT,
            absl::StrCat("state needs ", n, " joint values, got ", req->positions_size())};
  }
  Eigen::VectorXd q(n);
  for (int i = 0; i < n; ++i) {
    const double v = req->positions(i);
    const auto& j = robot_.joints()[static_cast<size_t>(i)];
    if (!std::isfinite(v)) {
      return {grpc::StatusCode::INVALID_ARGUMENT,
              absl::StrCat("state joint ", j.name, " is not finite (", v, ")")};
    }
    const double margin = kStateLimitMargin * (j.max - j.min) + 1e-9;
    if (v < j.min - margin || v > j.max + margin) {
      return {grpc::StatusCode::INVALID_ARGUMENT,
              absl::StrCat("state joint ", j.name, " = ", v, " is outside its limits [", j.min,
                           ", ", j.max, "]")};
    }
    q[i] = v;
  }
  std::vector<double> all(req->all_positions_rad_or_m().begin(),
                          req->all_positions_rad_or_m().end());
  if (!all.empty()) {
    const auto& joints = robot_.joints();
    if (all.size() != joints.size()) {
      return {grpc::StatusCode::INVALID_ARGUMENT,
              absl::StrCat("all_positions_rad_or_m needs ", joints.size(), " joint values, got ",
                           all.size())};
    }
    for (size_t i = 0; i < all.size(); ++i) {
      const auto& j = joints[i];
      const double margin = kStateLimitMargin * (j.max - j.min) + 1e-9;
      if (!std::isfinite(all[i]) || all[i] < j.min - margin || all[i] > j.max + margin) {
        return {grpc::StatusCode::INVALID_ARGUMENT,
                absl::StrCat("all_positions_rad_or_m: joint ", j.name, " = ", all[i],
                             " is not finite within its limits [", j.min, ", ", j.max, "]")};
      }
    }
  }
  std::lock_guard<std::mutex> lock(mu_);
  const bool first = !state_;
  state_ = q;
  state_all_ = std::move(all);
  if (first) RequestReplanLocked();
  return grpc::Status::OK;
}

grpc::Status PlanningServiceImpl::Trajectories(grpc::ServerContext* ctx,
                                               const v1::SubscribeTrajectoriesRequest*,
                                               grpc::ServerWriter<v1::Trajectory>* writer) {
  return trajectories_.Serve(ctx, writer, trajectories_.Subscribe());
}

grpc::Status PlanningServiceImpl::GetStatus(grpc::ServerContext*,
                                            const v1::GetPlanningStatusRequest*,
                                            v1::PlanningStatus* resp) {
  std::lock_guard<std::mutex> lock(mu_);
  resp->set_cspace_updates(cspace_updates_);
  resp->set_trajectories(seq_);
  resp->set_has_goal(goal_.has_value());
  resp->set_has_state(state_.has_value());
  resp->set_cspace_connected(connected_.load());
  resp->set_last_status(last_status_);
  resp->set_cspace_error(cspace_error_);
  resp->set_exact_checks(ws_grid_.has_value() && !state_all_.empty());
  return grpc::Status::OK;
}

}  // namespace ilot::planningsvc
