// Randomised people for soak tests: scripts (Person::script) drawn from a seed over a scenario's
// zones, stations and robot base, in the forms the cell simulator runs (walk, stand-and-reach,
// wander). Each person idles far from the robot, then runs episodes separated by idle times:
//   pass_by      walks across a collaborative zone at up to max_speed_mps
//   approach     walks straight at the robot at max_speed_mps, stops 0.5-1.0 m from its base
//                (outside every robot-only zone), stands 2-5 s
//   reach        stands at the edge of a collaborative zone facing the robot and reaches in
//                (over the table), 4-15 s
//   stand_in_path stands on the floor under the straight line between two consecutive cycle
//                stations' flanges (at least 0.45 m from the base), 3-10 s
//   wander       walks through 3-6 random points inside a collaborative zone at 0.5-1.2 m/s
//   robot_only   walks into a robot-only zone, stays 1-3 s (what the zone stop is for)
// and walks back to its idle spot. Several people (min_people..max_people) run independent
// scripts, so they overlap. Deterministic for (scenario, seed, options).
//   SoakPeople p = RandomPeople(scenario, seed, {.duration_s = 3600});
//   scenario.people = p.people;
#pragma once
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "ilot/scenario/scenario.h"

namespace ilot::scenario {

struct SoakPeopleOptions {
  double duration_s = 3600.0;  ///< scripts cover at least this long (then the idle step runs)
  int min_people = 2;
  int max_people = 3;
  double max_speed_mps = 1.6;
  double idle_min_s = 10.0, idle_max_s = 50.0;  ///< between episodes
  double away_m = 3.5;  ///< idle spot: this far from the robot base, towards a human-only zone
};

struct SoakPeople {
  std::vector<Person> people;
  std::map<std::string, int> episodes;  ///< per episode kind (names above)
};

/// People for `scenario` (its zones in W, its cycle stations, its robot base). Episode kinds
/// whose zones the scenario lacks are skipped.
SoakPeople RandomPeople(const Scenario& scenario, std::uint64_t seed,
                        const SoakPeopleOptions& options = {});

}  // namespace ilot::scenario
