#include "mission_service.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "ilot/mission/validate.h"
#include "ilot/rpc/client.h"
#include "ilot/rpc/server.h"
#include "mission_convert.h"

namespace ilot::missionsvc {
namespace {

constexpr std::chrono::milliseconds kCallTimeout{200};
constexpr char kLog[] = "mission";
constexpr std::size_t kWatchBatch = 256;
constexpr uint32_t kDefaultPageSize = 50, kMaxPageSize = 500;

grpc::Status Invalid(const std::string& what) { return {grpc::StatusCode::INVALID_ARGUMENT, what}; }

grpc::Status Reply(const absl::StatusOr<mission::Mission>& m, v1::Mission* resp) {
  if (!m.ok()) return rpc::ToGrpc(m.status());
  ToProto(*m, resp);
  return grpc::Status::OK;
}

}  // namespace

GrpcCell::GrpcCell(const Endpoints& e, const rpc::Credentials& credentials)
    : planning_(v1::PlanningService::NewStub(rpc::MakeChannel(e.planning, credentials))),
      controller_(v1::ControllerService::NewStub(rpc::MakeChannel(e.controller, credentials))),
      cspace_(v1::CSpaceService::NewStub(rpc::MakeChannel(e.cspace, credentials))) {}

absl::Status GrpcCell::SetGoal(std::span<const double> q_planning) {
  v1::SetGoalRequest req;
  req.mutable_joints()->mutable_values()->Assign(q_planning.begin(), q_planning.end());
  grpc::ClientContext ctx;
  rpc::SetDeadline(ctx, kCallTimeout);
  v1::SetGoalResponse resp;
  const grpc::Status st = planning_->SetGoal(&ctx, req, &resp);
  if (st.error_code() == grpc::StatusCode::INVALID_ARGUMENT) return rpc::ToAbsl(st);
  if (!st.ok()) {
    return absl::UnavailableError(absl::StrCat("planning SetGoal: ", st.error_message()));
  }
  return absl::OkStatus();
}

absl::StatusOr<std::vector<double>> GrpcCell::Joints() {
  grpc::ClientContext ctx;
  rpc::SetDeadline(ctx, kCallTimeout);
  v1::ControllerState s;
  const grpc::Status st = controller_->GetState(&ctx, {}, &s);
  std::lock_guard<std::mutex> lock(mu_);
  connected_ = st.ok();
  if (!st.ok()) {
    return absl::UnavailableError(absl::StrCat("controller GetState: ", st.error_message()));
  }
  last_ = s;
  return std::vector<double>(s.positions_rad_or_m().begin(), s.positions_rad_or_m().end());
}

absl::Status GrpcCell::SetPart(const std::string& part, bool enabled) {
  v1::SetPartRequest req;
  req.set_part(part);
  req.set_enabled(enabled);
  grpc::ClientContext ctx;
  rpc::SetDeadline(ctx, kCallTimeout);
  v1::SetPartResponse resp;
  const grpc::Status st = cspace_->SetPart(&ctx, req, &resp);
  if (!st.ok()) {
    return absl::UnavailableError(absl::StrCat("cspace SetPart: ", st.error_message()));
  }
  return absl::OkStatus();
}

std::string GrpcCell::Diagnosis() {
  grpc::ClientContext ctx;
  rpc::SetDeadline(ctx, kCallTimeout);
  v1::PlanningStatus ps;
  std::string out;
  if (const grpc::Status st = planning_->GetStatus(&ctx, {}, &ps); st.ok()) {
    out = absl::StrCat("planning: ", ps.trajectories(), " trajectories on ", ps.cspace_updates(),
                       " cspace updates, last ", v1::PlanStatus_Name(ps.last_status()),
                       ps.has_state() ? "" : ", no robot state");
  } else {
    out = "planning unreachable: " + st.error_message();
  }
  bool connected = false;
  const v1::ControllerState cs = last_state(&connected);
  if (connected) {
    absl::StrAppend(&out, "; controller: override ", cs.speed_override(),
                    cs.protective_stop() ? ", protective stop" : "",
                    cs.supervisor_timeout() ? ", supervisor stop" : "");
  }
  return out;
}

v1::ControllerState GrpcCell::last_state(bool* connected) const {
  std::lock_guard<std::mutex> lock(mu_);
  *connected = connected_;
  return last_;
}

absl::StatusOr<std::unique_ptr<MissionServiceImpl>> MissionServiceImpl::Create(
    scenario::Scenario scenario, const robot::RobotModel& planning_robot,
    const std::string& db_path, Endpoints endpoints, mission::ExecutorConfig config,
    std::shared_ptr<const rpc::Credentials> credentials, prometheus::Registry& registry,
    const util::Clock& clock) {
  if (absl::Status st = scenario::CheckPlanningRobot(scenario, planning_robot); !st.ok()) return st;
  config.planning_joints.clear();
  for (const robot::CSpaceAxis& ax : planning_robot.axes()) {
    config.planning_joints.push_back(ax.joint);
  }
  auto store = mission::MissionStore::Open(db_path, clock);
  if (!store.ok()) return store.status();
  return std::unique_ptr<MissionServiceImpl>(new MissionServiceImpl(
      std::move(scenario), planning_robot, *std::move(store), std::move(endpoints),
      std::move(config), std::move(credentials), registry, clock));
}

MissionServiceImpl::MissionServiceImpl(scenario::Scenario scenario,
                                       robot::RobotModel planning_robot,
                                       std::unique_ptr<mission::MissionStore> store,
                                       Endpoints endpoints, mission::ExecutorConfig config,
                                       std::shared_ptr<const rpc::Credentials> credentials,
                                       prometheus::Registry& registry, const util::Clock& clock)
    : scenario_(std::move(scenario)),
      planning_robot_(std::move(planning_robot)),
      store_(std::move(store)),
      endpoints_(std::move(endpoints)),
      credentials_(std::move(credentials)),
      clock_(clock),
      cell_(endpoints_, *credentials_),
      executor_(*store_, cell_, clock, std::move(config)),
      submits_(prometheus::BuildCounter()
                   .Name("ilot_mission_submits_total")
                   .Help("Submit calls by result (created, repeat, invalid, conflict, error, "
                         "rate_limited)")
                   .Register(registry)),
      events_(prometheus::BuildCounter()
                  .Name("ilot_mission_events_total")
                  .Help("Mission events committed, by type")
                  .Register(registry)),
      cycle_time_(
          prometheus::BuildHistogram()
              .Name("ilot_mission_task_cycle_seconds")
              .Help("Cycle time of each pick-and-place task (start to release)")
              .Register(registry)
              .Add({}, prometheus::Histogram::BucketBoundaries{1, 2, 3, 5, 8, 13, 21, 34, 55, 89})),
      executor_errors_(prometheus::BuildCounter()
                           .Name("ilot_mission_executor_errors_total")
                           .Help("Executor steps that failed (store or cell unavailable)")
                           .Register(registry)
                           .Add({})),
      safety_connected_(prometheus::BuildGauge()
                            .Name("ilot_mission_safety_connected")
                            .Help("1 while the safety monitor's risk samples are fresh")
                            .Register(registry)
                            .Add({})),
      active_(prometheus::BuildGauge()
                  .Name("ilot_mission_active_id")
                  .Help("Id of the mission that owns the robot, 0: none")
                  .Register(registry)
                  .Add({})) {
  for (const char* r : {"created", "repeat", "invalid", "conflict", "error", "rate_limited"}) {
    submits_.Add({{"result", r}});
  }
  counted_sequence_ = store_->last_sequence();
  SetSubmitRateLimit({});
  // Until the safety monitor is heard from, the robot is taken as stopped.
  executor_.SetSafety(true, "safety monitor: not connected yet");
}

MissionServiceImpl::~MissionServiceImpl() { Close(); }

void MissionServiceImpl::SetSubmitRateLimit(const util::RateLimitConfig& config) {
  submit_limit_ = std::make_unique<util::KeyedRateLimiter>(config, clock_);
}

void MissionServiceImpl::Start() {
  std::shared_ptr<v1::SafetyMonitorService::Stub> safety =
      v1::SafetyMonitorService::NewStub(rpc::MakeChannel(endpoints_.safety, *credentials_));
  risk_follower_ = std::make_unique<rpc::StreamFollower<v1::RiskSample>>(
      kLog, "safety-monitor Risk at " + endpoints_.safety,
      [safety](grpc::ClientContext* c) { return safety->Risk(c, {}); },
      [this](const v1::RiskSample& s) {
        std::lock_guard<std::mutex> lock(mu_);
        risk_ = s;
        risk_at_ns_ = clock_.MonotonicNs();
      });
  decision_follower_ = std::make_unique<rpc::StreamFollower<v1::SafetyDecision>>(
      kLog, "safety-monitor Decisions at " + endpoints_.safety,
      [safety](grpc::ClientContext* c) { return safety->Decisions(c, {}); },
      [this](const v1::SafetyDecision& d) {
        std::lock_guard<std::mutex> lock(mu_);
        stop_reason_ = d.reason();
      });
  if (!endpoints_.perception.empty()) {
    std::shared_ptr<v1::PerceptionService::Stub> perception =
        v1::PerceptionService::NewStub(rpc::MakeChannel(endpoints_.perception, *credentials_));
    people_follower_ = std::make_unique<rpc::StreamFollower<v1::PeopleUpdate>>(
        kLog, "perception People at " + endpoints_.perception,
        [perception](grpc::ClientContext* c) { return perception->People(c, {}); },
        [this](const v1::PeopleUpdate& u) {
          std::lock_guard<std::mutex> lock(mu_);
          people_ = static_cast<uint32_t>(u.people_size());
        });
  }
  thread_ = std::thread([this] { ExecutorLoop(); });
}

void MissionServiceImpl::Close() {
  if (closed_.exchange(true)) return;
  stop_.request_stop();
  telemetry_.Close();
  store_->WakeAll();
  if (risk_follower_) risk_follower_->Close();
  if (decision_follower_) decision_follower_->Close();
  if (people_follower_) people_follower_->Close();
  if (thread_.joinable()) thread_.join();
}

void MissionServiceImpl::FeedSafety() {
  bool stop = true;
  std::string reason;
  {
    std::lock_guard<std::mutex> lock(mu_);
    const int64_t now = clock_.MonotonicNs();
    if (risk_at_ns_ < 0) {
      reason = "safety monitor: not connected yet";
    } else if (now - risk_at_ns_ > kSafetyStaleNs) {
      reason = "safety monitor: no risk sample for over 1 s";
    } else {
      stop = risk_.protective_stop();
      reason = stop_reason_.empty() ? "protective stop" : "protective stop: " + stop_reason_;
    }
  }
  safety_connected_.Set(reason.rfind("safety monitor:", 0) == 0 ? 0.0 : 1.0);
  executor_.SetSafety(stop, reason);
}

void MissionServiceImpl::CountNewEvents() {
  auto events = store_->EventsAfter(counted_sequence_, 0, 1000);
  if (!events.ok()) return;
  for (const mission::Event& e : *events) {
    events_.Add({{"type", mission::ToString(e.type)}}).Increment();
    if (e.type == mission::EventType::kTaskDone) cycle_time_.Observe(e.cycle_time_s);
    if (e.type == mission::EventType::kAborted || e.type == mission::EventType::kHeld ||
        e.type == mission::EventType::kRecovered) {
      rpc::Log(
          kLog, "INFO",
          absl::StrCat("mission ", e.mission_id, " ", mission::ToString(e.type), ": ", e.detail));
    }
    counted_sequence_ = e.sequence;
  }
}

void MissionServiceImpl::PublishTelemetry(uint64_t sequence) {
  (void)cell_.Joints();  // refreshes the joint state even when the executor is idle
  bool controller = false;
  const v1::ControllerState cs = cell_.last_state(&controller);
  const mission::ExecutorSnapshot snap = executor_.snapshot();
  v1::CellTelemetry t;
  t.mutable_header()->set_sequence(sequence);
  t.mutable_header()->set_publish_time_unix_ns(clock_.UnixNs());
  *t.mutable_joint_positions() = cs.positions_rad_or_m();
  *t.mutable_joint_velocities() = cs.velocities();
  t.set_controller_connected(controller);
  {
    std::lock_guard<std::mutex> lock(mu_);
    const bool fresh = risk_at_ns_ >= 0 && clock_.MonotonicNs() - risk_at_ns_ <= kSafetyStaleNs;
    t.mutable_header()->set_source_time_unix_ns(risk_.header().source_time_unix_ns());
    t.set_safety_connected(fresh);
    t.set_speed_override(fresh ? risk_.speed_override() : 0.0);
    t.set_protective_stop(!fresh || risk_.protective_stop());
    t.set_stop_reason(!fresh ? "safety monitor: no fresh risk sample"
                             : (risk_.protective_stop() ? stop_reason_ : ""));
    double sep = std::numeric_limits<double>::infinity();
    for (const v1::ControlPointRisk& p : risk_.points()) {
      *t.add_risk() = p;
      sep = std::min(sep, p.separation_m());
    }
    t.set_min_separation_m(sep);
    t.set_people(people_);
  }
  t.set_mission_id(snap.mission_id);
  if (snap.mission_id != 0) t.set_mission_state(static_cast<v1::MissionState>(snap.state));
  t.set_task(snap.task);
  t.set_phase(mission::ToString(snap.phase));
  active_.Set(static_cast<double>(snap.mission_id));
  telemetry_.Publish(t);
}

void MissionServiceImpl::ExecutorLoop() {
  std::string last_error;
  int64_t next = clock_.MonotonicNs();
  int64_t next_telemetry = next;
  uint64_t telemetry_seq = 0;
  while (!stop_.stop_requested()) {
    FeedSafety();
    const absl::Status st = executor_.Step();
    if (!st.ok()) {
      executor_errors_.Increment();
      if (std::string(st.message()) != last_error) {
        last_error = std::string(st.message());
        rpc::Log(kLog, "WARN", "executor: " + last_error);
      }
    } else {
      last_error.clear();
    }
    CountNewEvents();
    const int64_t now = clock_.MonotonicNs();
    if (now >= next_telemetry) {
      PublishTelemetry(++telemetry_seq);
      next_telemetry = now + kTelemetryNs;
    }
    next += kStepNs;
    if (now > next + kStepNs) next = now;  // overran: no burst of catch-up steps
    clock_.SleepUntil(next, stop_.get_token());
  }
}

grpc::Status MissionServiceImpl::Submit(grpc::ServerContext* ctx,
                                        const v1::SubmitMissionRequest* req,
                                        v1::SubmitMissionResponse* resp) {
  mission::MissionRequest r = FromProto(*req);
  r.submitted_by = rpc::CallerName(*ctx);
  if (!submit_limit_->TryAcquire(r.submitted_by)) {
    submits_.Add({{"result", "rate_limited"}}).Increment();
    const util::RateLimitConfig& c = submit_limit_->config();
    return {grpc::StatusCode::RESOURCE_EXHAUSTED,
            absl::StrFormat("submission rate limit: caller '%s' may submit %g missions a second "
                            "(burst %g); retry in %.2f s",
                            r.submitted_by, c.rate_per_s, c.burst,
                            submit_limit_->RetryAfterS(r.submitted_by))};
  }
  auto valid =
      mission::Validate(r, scenario_.stations, scenario_.robot, clock_.UnixNs(), &planning_robot_);
  if (!valid.ok()) {
    submits_.Add({{"result", "invalid"}}).Increment();
    return rpc::ToGrpc(valid.status());
  }
  auto res = store_->Submit(*valid);
  if (!res.ok()) {
    submits_.Add({{"result", absl::IsAlreadyExists(res.status()) ? "conflict" : "error"}})
        .Increment();
    return rpc::ToGrpc(res.status());
  }
  submits_.Add({{"result", res->created ? "created" : "repeat"}}).Increment();
  if (res->created) {
    rpc::Log(kLog, "INFO",
             absl::StrCat("mission ", res->mission.id, " submitted by ", r.submitted_by, ": ",
                          res->mission.tasks.size(), " tasks, priority ", r.priority));
  }
  ToProto(res->mission, resp->mutable_mission());
  resp->set_created(res->created);
  return grpc::Status::OK;
}

grpc::Status MissionServiceImpl::Get(grpc::ServerContext* /*ctx*/, const v1::GetMissionRequest* req,
                                     v1::Mission* resp) {
  if (req->id() == 0) return Invalid("id: required");
  return Reply(store_->Get(req->id()), resp);
}

grpc::Status MissionServiceImpl::List(grpc::ServerContext* /*ctx*/,
                                      const v1::ListMissionsRequest* req,
                                      v1::ListMissionsResponse* resp) {
  auto states = StatesFromProto(*req);
  if (!states.ok()) return rpc::ToGrpc(states.status());
  auto after = ParsePageToken(req->page_token());
  if (!after.ok()) return rpc::ToGrpc(after.status());
  if (req->page_size() > kMaxPageSize) {
    return Invalid(absl::StrCat("page_size: ", req->page_size(), " above ", kMaxPageSize));
  }
  const uint32_t size = req->page_size() == 0 ? kDefaultPageSize : req->page_size();
  auto page = store_->List(*states, *after, size);
  if (!page.ok()) return rpc::ToGrpc(page.status());
  for (const mission::Mission& m : page->missions) ToProto(m, resp->add_missions());
  resp->set_next_page_token(PageToken(page->next_after_id));
  return grpc::Status::OK;
}

grpc::Status MissionServiceImpl::Cancel(grpc::ServerContext* ctx,
                                        const v1::CancelMissionRequest* req, v1::Mission* resp) {
  if (req->id() == 0) return Invalid("id: required");
  if (absl::Status st = mission::ValidateReason(req->reason(), "reason"); !st.ok()) {
    return rpc::ToGrpc(st);
  }
  const std::string who = rpc::CallerName(*ctx);
  return Reply(store_->Cancel(req->id(), req->reason().empty() ? "cancelled by " + who
                                                               : req->reason() + " (" + who + ")"),
               resp);
}

grpc::Status MissionServiceImpl::Hold(grpc::ServerContext* ctx, const v1::HoldMissionRequest* req,
                                      v1::Mission* resp) {
  if (req->id() == 0) return Invalid("id: required");
  if (absl::Status st = mission::ValidateReason(req->reason(), "reason"); !st.ok()) {
    return rpc::ToGrpc(st);
  }
  const std::string who = rpc::CallerName(*ctx);
  return Reply(store_->Hold(req->id(), req->reason().empty() ? "held by " + who
                                                             : req->reason() + " (" + who + ")"),
               resp);
}

grpc::Status MissionServiceImpl::Resume(grpc::ServerContext* /*ctx*/,
                                        const v1::ResumeMissionRequest* req, v1::Mission* resp) {
  if (req->id() == 0) return Invalid("id: required");
  return Reply(store_->Resume(req->id()), resp);
}

grpc::Status MissionServiceImpl::Watch(grpc::ServerContext* ctx,
                                       const v1::WatchMissionsRequest* req,
                                       grpc::ServerWriter<v1::MissionEvent>* writer) {
  uint64_t cursor = req->after_sequence();
  if (cursor > store_->last_sequence()) {
    return {grpc::StatusCode::OUT_OF_RANGE,
            absl::StrCat("after_sequence: ", cursor, " is beyond the newest event ",
                         store_->last_sequence(), " (a sequence from another cell's store?)")};
  }
  while (true) {
    if (closed_) return {grpc::StatusCode::UNAVAILABLE, "shutting down"};
    if (ctx->IsCancelled()) return grpc::Status::CANCELLED;
    // Read the newest sequence before the query: an event committed after it wakes the wait.
    const uint64_t observed = store_->last_sequence();
    auto events = store_->EventsAfter(cursor, req->mission_id(), kWatchBatch);
    if (!events.ok()) return rpc::ToGrpc(events.status());
    for (const mission::Event& e : *events) {
      v1::MissionEvent out;
      ToProto(e, &out);
      out.mutable_header()->set_publish_time_unix_ns(clock_.UnixNs());
      if (!writer->Write(out)) return grpc::Status::CANCELLED;
      cursor = e.sequence;
    }
    if (events->size() == kWatchBatch) continue;  // more to replay
    // Every event up to `observed` was committed before the query, so it was read (or belongs
    // to another mission): the cursor moves past it even when filtered.
    cursor = std::max(cursor, observed);
    store_->WaitForEventAfter(cursor, std::chrono::milliseconds(200));
  }
}

grpc::Status MissionServiceImpl::Telemetry(grpc::ServerContext* ctx,
                                           const v1::TelemetryRequest* /*req*/,
                                           grpc::ServerWriter<v1::CellTelemetry>* writer) {
  return telemetry_.Serve(ctx, writer, telemetry_.Subscribe());
}

}  // namespace ilot::missionsvc
