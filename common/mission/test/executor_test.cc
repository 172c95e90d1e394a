#include "ilot/mission/executor.h"

#include <gtest/gtest.h>

#include <algorithm>

#include "test_util.h"

namespace ilot::mission {
namespace {

using testing::Tasks;
constexpr int64_t kStepNs = 20'000'000;  // the service's step period

// A robot of 3 joints whose planning joints are 0 and 1; it reaches each goal `move_steps`
// steps after it was sent (or never, with `stuck`).
class FakeCell : public Cell {
 public:
  absl::Status SetGoal(std::span<const double> goal) override {
    goals.emplace_back(goal.begin(), goal.end());
    if (refuse) return absl::InvalidArgumentError("goal: in collision");
    if (unavailable) return absl::UnavailableError("planning down");
    steps_left = move_steps;
    return absl::OkStatus();
  }
  absl::StatusOr<std::vector<double>> Joints() override {
    if (!stuck && !goals.empty() && steps_left-- <= 0) {
      q[0] = goals.back()[0];
      q[1] = goals.back()[1];
    }
    return q;
  }
  absl::Status SetPart(const std::string& part, bool enabled) override {
    parts.emplace_back(part, enabled);
    return absl::OkStatus();
  }
  std::vector<double> q{0.0, 0.0, 0.0};
  std::vector<std::vector<double>> goals;
  std::vector<std::pair<std::string, bool>> parts;
  int move_steps = 5, steps_left = 0;
  bool stuck = false, refuse = false, unavailable = false;
};

class ExecutorTest : public ::testing::Test {
 protected:
  void SetUp() override {
    path_ = testing::FreshDir(::testing::UnitTest::GetInstance()->current_test_info()->name()) +
            "/cell.db";
    config_.planning_joints = {0, 1};
    config_.dwell_s = 0.1;
    config_.move_timeout_s = 2.0;
    config_.resume_after_s = 0.2;
    config_.part = "box";
    Reopen();
  }
  void Reopen() {
    dut_.reset();
    store_.reset();
    auto s = MissionStore::Open(path_, clock_);
    ASSERT_TRUE(s.ok()) << s.status();
    store_ = *std::move(s);
    dut_ = std::make_unique<Executor>(*store_, cell_, clock_, config_);
  }
  // Steps until `pred` or `max_steps`; time advances one period per step.
  template <class Pred>
  bool RunUntil(Pred pred, int max_steps = 2000) {
    for (int i = 0; i < max_steps; ++i) {
      const absl::Status st = dut_->Step();
      EXPECT_TRUE(st.ok() || absl::IsUnavailable(st)) << st;
      if (pred()) return true;
      clock_.AdvanceNs(kStepNs);
    }
    return false;
  }
  State StateOf(uint64_t id) { return store_->Get(id)->state; }
  std::vector<Event> Events(uint64_t id) {
    absl::StatusOr<std::vector<Event>> ev = store_->EventsAfter(0, id, 10000);
    EXPECT_TRUE(ev.ok()) << ev.status();
    return ev.ok() ? *std::move(ev) : std::vector<Event>{};
  }
  std::vector<EventType> Types(uint64_t id) {
    std::vector<EventType> t;
    for (const Event& e : Events(id)) t.push_back(e.type);
    return t;
  }
  uint64_t Submit(ValidMission v) {
    auto r = store_->Submit(v);
    EXPECT_TRUE(r.ok()) << r.status();
    return r->mission.id;
  }

  util::SimulatedClock clock_;
  std::string path_;
  FakeCell cell_;
  ExecutorConfig config_;
  std::unique_ptr<MissionStore> store_;
  std::unique_ptr<Executor> dut_;
};

TEST_F(ExecutorTest, RunsEveryTaskInOrderWithGraspReleaseAndCycleTimes) {
  const uint64_t id = Submit(Tasks(2));
  ASSERT_TRUE(RunUntil([&] { return StateOf(id) == State::kCompleted; }));
  EXPECT_EQ(Types(id), (std::vector<EventType>{
                           EventType::kSubmitted, EventType::kStarted, EventType::kTaskStarted,
                           EventType::kGrasped, EventType::kTaskDone, EventType::kTaskStarted,
                           EventType::kGrasped, EventType::kTaskDone, EventType::kCompleted}));
  // Goals: pick, place of each task, in planning joints.
  ASSERT_EQ(cell_.goals.size(), 4u);
  EXPECT_EQ(cell_.goals[0], (std::vector<double>{0.1, 0.0}));
  EXPECT_EQ(cell_.goals[1], (std::vector<double>{-0.1, 0.5}));
  EXPECT_EQ(cell_.goals[2], (std::vector<double>{0.2, 0.0}));
  EXPECT_EQ(cell_.goals[3], (std::vector<double>{-0.2, 0.5}));
  // Part: off at each task start, on at the grasp, off at the release.
  const std::vector<std::pair<std::string, bool>> parts = {
      {"box", false}, {"box", true}, {"box", false}, {"box", false}, {"box", true}, {"box", false}};
  EXPECT_EQ(cell_.parts, parts);
  auto m = store_->Get(id);
  ASSERT_TRUE(m.ok());
  // Per task: two moves of 5 steps (+1 to see the arrival) and two dwells of 0.1 s = 5 steps.
  for (const TaskRecord& t : m->tasks) {
    EXPECT_TRUE(t.done);
    EXPECT_EQ(t.attempts, 1u);
    EXPECT_GT(t.cycle_time_s, 0.3);
    EXPECT_LT(t.cycle_time_s, 0.5);
  }
  EXPECT_EQ(dut_->snapshot().mission_id, 0u);
}

TEST_F(ExecutorTest, HigherPriorityRunsFirstOneAtATime) {
  const uint64_t low = Submit(Tasks(1, 1)), high = Submit(Tasks(1, 9));
  ASSERT_TRUE(RunUntil([&] { return StateOf(high) == State::kRunning; }));
  EXPECT_EQ(StateOf(low), State::kQueued);
  ASSERT_TRUE(RunUntil([&] { return StateOf(high) == State::kCompleted; }));
  ASSERT_TRUE(RunUntil([&] { return StateOf(low) == State::kCompleted; }));
  EXPECT_LT(Events(high).back().sequence, Events(low)[1].sequence) << "low started after high";
}

TEST_F(ExecutorTest, ProtectiveStopHoldsAndResumesWhenClear) {
  const uint64_t id = Submit(Tasks(1));
  ASSERT_TRUE(RunUntil([&] { return dut_->snapshot().phase == Phase::kToPick; }));
  dut_->SetSafety(true, "zone:robot_only");
  ASSERT_TRUE(RunUntil([&] { return StateOf(id) == State::kHeld; }, 1));
  EXPECT_FALSE(store_->Get(id)->held_by_operator);
  EXPECT_EQ(store_->Get(id)->reason, "zone:robot_only");
  EXPECT_EQ(dut_->snapshot().phase, Phase::kHeld);
  // Held for 3 s: longer than the move timeout, which does not count held time.
  EXPECT_FALSE(RunUntil([&] { return StateOf(id) != State::kHeld; }, 150));
  dut_->SetSafety(false, "");
  // Not before resume_after_s (0.2 s = 10 steps).
  EXPECT_FALSE(RunUntil([&] { return StateOf(id) != State::kHeld; }, 9));
  ASSERT_TRUE(RunUntil([&] { return StateOf(id) == State::kRunning; }, 3));
  ASSERT_TRUE(RunUntil([&] { return StateOf(id) == State::kCompleted; }));
  const auto t = Types(id);
  EXPECT_EQ(std::count(t.begin(), t.end(), EventType::kTaskStarted), 1)
      << "an automatic resume goes on where it was";
  EXPECT_EQ(std::count(t.begin(), t.end(), EventType::kResumed), 1);
  EXPECT_GT(store_->Get(id)->tasks[0].cycle_time_s, 3.0) << "held time is in the cycle time";
}

TEST_F(ExecutorTest, NothingStartsDuringAStop) {
  dut_->SetSafety(true, "stale:joints");
  const uint64_t id = Submit(Tasks(1));
  EXPECT_FALSE(RunUntil([&] { return StateOf(id) != State::kQueued; }, 50));
  dut_->SetSafety(false, "");
  ASSERT_TRUE(RunUntil([&] { return StateOf(id) == State::kCompleted; }));
}

TEST_F(ExecutorTest, OperatorHoldStopsTheRobotAndResumeRerunsTheTask) {
  const uint64_t id = Submit(Tasks(1));
  ASSERT_TRUE(RunUntil([&] { return dut_->snapshot().phase == Phase::kToPlace; }));
  ASSERT_TRUE(store_->Hold(id, "check the gripper").ok());
  cell_.stuck = true;
  cell_.q = {0.05, 0.3, 0.0};  // where the robot is
  ASSERT_TRUE(RunUntil([&] { return dut_->snapshot().mission_id == 0; }, 1));
  EXPECT_EQ(cell_.goals.back(), (std::vector<double>{0.05, 0.3})) << "stopped where it is";
  EXPECT_FALSE(RunUntil([&] { return StateOf(id) != State::kHeld; }, 50));
  ASSERT_TRUE(store_->Resume(id).ok());
  cell_.stuck = false;
  ASSERT_TRUE(RunUntil([&] { return StateOf(id) == State::kCompleted; }));
  auto m = store_->Get(id);
  EXPECT_EQ(m->tasks[0].attempts, 2u);
  const auto t = Types(id);
  EXPECT_EQ(std::count(t.begin(), t.end(), EventType::kTaskStarted), 2);
  EXPECT_EQ(std::count(t.begin(), t.end(), EventType::kStarted), 2);
  EXPECT_EQ(std::count(t.begin(), t.end(), EventType::kTaskDone), 1);
}

TEST_F(ExecutorTest, CancelStopsTheRobot) {
  const uint64_t id = Submit(Tasks(3));
  ASSERT_TRUE(RunUntil([&] { return store_->Get(id)->current_task == 1; }));
  ASSERT_TRUE(store_->Cancel(id, "order withdrawn").ok());
  const std::size_t goals = cell_.goals.size();
  ASSERT_TRUE(RunUntil([&] { return dut_->snapshot().mission_id == 0; }, 1));
  EXPECT_EQ(cell_.goals.size(), goals + 1);
  EXPECT_FALSE(RunUntil([&] { return cell_.goals.size() > goals + 1; }, 50)) << "idle";
  EXPECT_EQ(StateOf(id), State::kCancelled);
}

TEST_F(ExecutorTest, AMoveThatNeverArrivesAbortsNamingTheTarget) {
  cell_.stuck = true;
  const uint64_t id = Submit(Tasks(2));
  ASSERT_TRUE(RunUntil([&] { return StateOf(id) == State::kAborted; }));
  const std::string reason = store_->Get(id)->reason;
  EXPECT_EQ(reason, "task 0: the robot did not reach the pick (station pick) within 2 s");
  EXPECT_NEAR(static_cast<double>(clock_.MonotonicNs()) * 1e-9, 2.0, 0.1);
}

TEST_F(ExecutorTest, PlanningRefusingTheGoalAborts) {
  cell_.refuse = true;
  const uint64_t id = Submit(Tasks(1));
  ASSERT_TRUE(RunUntil([&] { return StateOf(id) == State::kAborted; }, 5));
  EXPECT_EQ(store_->Get(id)->reason,
            "task 0: planning refused the pick (station pick): goal: in collision");
}

TEST_F(ExecutorTest, PlanningUnavailableIsRetried) {
  cell_.unavailable = true;
  const uint64_t id = Submit(Tasks(1));
  EXPECT_FALSE(RunUntil([&] { return StateOf(id) != State::kRunning; }, 20));
  EXPECT_GE(cell_.goals.size(), 15u) << "sent again at every step";
  cell_.unavailable = false;
  ASSERT_TRUE(RunUntil([&] { return StateOf(id) == State::kCompleted; }));
}

TEST_F(ExecutorTest, DeadlinePassedBeforeStartAborts) {
  ValidMission v = Tasks(1);
  v.deadline_unix_ns = clock_.UnixNs() + 1'000'000'000;
  dut_->SetSafety(true, "zone:robot_only");  // keeps it queued
  const uint64_t id = Submit(v);
  EXPECT_FALSE(RunUntil([&] { return StateOf(id) != State::kQueued; }, 60));
  dut_->SetSafety(false, "");
  ASSERT_TRUE(RunUntil([&] { return StateOf(id) == State::kAborted; }, 20));
  EXPECT_EQ(store_->Get(id)->reason, "deadline passed before start");
}

// The documented restart rule: the mission that was running goes on with its current task, run
// again from its start; tasks done never run again.
TEST_F(ExecutorTest, RestartResumesTheCurrentTaskFromItsStart) {
  const uint64_t id = Submit(Tasks(3));
  ASSERT_TRUE(RunUntil([&] {
    auto m = store_->Get(id);
    return m->current_task == 1 && dut_->snapshot().phase == Phase::kToPlace;
  }));
  const std::size_t goals = cell_.goals.size();
  Reopen();  // the process died: a new store and executor on the same file
  ASSERT_TRUE(RunUntil([&] { return StateOf(id) == State::kCompleted; }));
  EXPECT_EQ(cell_.goals[goals], (std::vector<double>{0.2, 0.0})) << "task 1 from its pick";
  auto m = store_->Get(id);
  EXPECT_EQ(m->tasks[0].attempts, 1u);
  EXPECT_EQ(m->tasks[1].attempts, 2u);
  EXPECT_EQ(m->tasks[2].attempts, 1u);
  const std::vector<Event> ev = Events(id);
  int done0 = 0, recovered = 0;
  for (const Event& e : ev) {
    done0 += e.type == EventType::kTaskDone && e.task == 0;
    if (e.type == EventType::kRecovered) {
      ++recovered;
      EXPECT_EQ(e.detail, "service restarted: task 1 runs again from its start");
    }
  }
  EXPECT_EQ(done0, 1);
  EXPECT_EQ(recovered, 1);
}

TEST_F(ExecutorTest, RestartWhileHeldWaitsForTheStopToClear) {
  const uint64_t id = Submit(Tasks(1));
  ASSERT_TRUE(RunUntil([&] { return dut_->snapshot().phase == Phase::kToPlace; }));
  dut_->SetSafety(true, "zone:robot_only");
  ASSERT_TRUE(RunUntil([&] { return StateOf(id) == State::kHeld; }, 2));
  Reopen();
  dut_->SetSafety(true, "zone:robot_only");
  EXPECT_FALSE(RunUntil([&] { return StateOf(id) != State::kHeld; }, 30));
  dut_->SetSafety(false, "");
  ASSERT_TRUE(RunUntil([&] { return StateOf(id) == State::kCompleted; }));
  EXPECT_EQ(store_->Get(id)->tasks[0].attempts, 2u);
}

}  // namespace
}  // namespace ilot::mission
