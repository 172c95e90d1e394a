#include "ilot/scenario/people_scripts.h"

#include <gtest/gtest.h>

#include "ilot/scenario/cell_simulator.h"

namespace ilot::scenario {
namespace {

double ScriptSeconds(const Person& p) {
  double t = 0;
  for (const BehaviourStep& s : p.script) t += s.duration_s;
  return t;
}

TEST(RandomPeople, DeterministicAndCoversTheDuration) {
  const Scenario sc = *Scenario::Load("scenarios/baxter-table.yaml");
  const SoakPeople a = RandomPeople(sc, 7, {.duration_s = 600});
  const SoakPeople b = RandomPeople(sc, 7, {.duration_s = 600});
  ASSERT_GE(a.people.size(), 2u);
  ASSERT_LE(a.people.size(), 3u);
  ASSERT_EQ(a.people.size(), b.people.size());
  EXPECT_EQ(a.episodes, b.episodes);
  for (std::size_t i = 0; i < a.people.size(); ++i) {
    EXPECT_GE(ScriptSeconds(a.people[i]), 600.0);
    ASSERT_EQ(a.people[i].script.size(), b.people[i].script.size());
    for (std::size_t k = 0; k < a.people[i].script.size(); ++k) {
      const BehaviourStep& s = a.people[i].script[k];
      EXPECT_EQ(s.waypoints_W, b.people[i].script[k].waypoints_W);
      if (s.type == BehaviourStep::Type::kWalk) {
        EXPECT_LE(s.speed_mps, 1.6 + 1e-12);
        EXPECT_GT(s.speed_mps, 0.0);
      }
    }
  }
  const SoakPeople c = RandomPeople(sc, 8, {.duration_s = 600});
  EXPECT_NE(a.people[0].script[0].duration_s, c.people[0].script[0].duration_s);
}

TEST(RandomPeople, EveryEpisodeKindOverAnHourAndNoTeleport) {
  const Scenario base = *Scenario::Load("scenarios/baxter-table.yaml");
  const SoakPeople p = RandomPeople(base, 3, {.duration_s = 3600});
  for (const char* kind :
       {"approach", "pass_by", "reach", "stand_in_path", "wander", "robot_only"}) {
    EXPECT_GT(p.episodes.count(kind) ? p.episodes.at(kind) : 0, 0) << kind;
  }
  // The simulator's people never jump: consecutive poses 10 ms apart move at most 1.6 m/s.
  Scenario sc = base;
  sc.sensors.clear();
  sc.people = p.people;
  auto sim = *CellSimulator::Create(sc);
  std::vector<Eigen::Vector2d> last;
  int in_cell = 0;                   // ticks with somebody in a collaborative or robot-only zone
  for (int k = 0; k < 20000; ++k) {  // 200 s
    sim->Step(0.01);
    const GroundTruth gt = sim->Truth();
    for (const auto& pt : gt.people) {
      if (pt.zone >= 0 &&
          sc.zones[static_cast<std::size_t>(pt.zone)].kind != ZoneKind::kHumanOnly) {
        ++in_cell;
        break;
      }
    }
    for (std::size_t i = 0; i < gt.people.size(); ++i) {
      const Eigen::Vector2d x = gt.people[i].pose.position_W;
      if (last.size() > i) {
        EXPECT_LE((x - last[i]).norm(), 1.6 * 0.01 + 1e-6) << i << " " << k;
      }
    }
    last.clear();
    for (const auto& pt : gt.people) last.push_back(pt.pose.position_W);
  }
  EXPECT_GT(in_cell, 1000);  // > 10 s of the 200 s
}

}  // namespace
}  // namespace ilot::scenario
