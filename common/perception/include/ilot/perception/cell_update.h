// The per-cell steps of SemanticGrid::Update (semantic_grid.h), as plain functions so that each
// can be tested on its own: the observation bits the sensor passes leave in a cell, the state
// machine that turns them into occupancy, knowledge and a base label, and the label diff.
//   cell::Rule rule = cell::Rule::Of(params, dt_s);
//   cell::State s{occupancy, knowledge};
//   CellLabel base = cell::Step(obs_bits, is_robot, rule, s);
#pragma once
#include <algorithm>
#include <cstdint>
#include <span>
#include <vector>

#include "ilot/perception/types.h"

namespace ilot::perception::cell {

/// Per-frame observation bits of a cell: a camera ray passes it clearly (miss), a ray ends in it
/// (hit; strong: the central ray or an exact footprint scan, not only the nearest surface of a
/// coarse window), it is partly hidden (partial), only the central ray passes it clearly (weak
/// miss), a LiDAR beam passes it (lidar miss; a line, not a footprint).
inline constexpr std::uint8_t kMiss = 1, kHit = 2, kPartial = 4, kWeakMiss = 8, kLidarMiss = 16,
                              kStrongHit = 32;

/// Occupancy of a cell never observed (and the value robot cells are held at).
inline constexpr float kPrior = 0.5f;

/// The constants of one frame's update (GridParams with the frame's knowledge loss).
struct Rule {
  float hit_increment = 0.7f;
  float miss_decrement = 0.5f;
  float loss = 0.0f;          ///< knowledge lost by an unobserved cell this frame
  float partial_loss = 0.6f;  ///< knowledge lost by a partly hidden cell (at least `loss`)
  float knowledge_threshold = 0.5f;
  float occupied_threshold = 0.6f;
  float free_threshold = 0.4f;
};

struct State {
  float occupancy = kPrior;
  float knowledge = 0.0f;
};

/// One frame of a non-background cell: updates `s` from the frame's observation bits and
/// returns its base label (robot, unknown, obstacle or free; people are labelled afterwards).
/// A hit in any sensor wins. A miss (camera or LiDAR) lowers occupancy, except that a free cell a
/// camera sees partly hidden turns unknown, and a LiDAR beam alone does not clear an occupied
/// cell a camera sees partly. Robot cells are robot, occupancy held at the prior.
inline CellLabel Step(std::uint8_t obs, bool robot, const Rule& rule, State& s) {
  float occ = s.occupancy, know = s.knowledge;
  const bool occupied = occ >= rule.occupied_threshold;
  const bool clear =
      (obs & kMiss) || (obs & kWeakMiss) || ((obs & kLidarMiss) && !(occupied && (obs & kPartial)));
  if ((obs & kHit) && !(obs & kStrongHit) && (obs & kMiss)) {
    // Only the nearest surface of a (coarse) window lies in the cell while another camera sees
    // clearly through it: an occupied cell stays so, a free one turns unknown.
    occ = std::max(occ, kPrior);
    know = 1.0f;
  } else if (obs & kHit) {
    occ = std::min(1.0f, occ + rule.hit_increment);
    know = 1.0f;
  } else if (clear && (obs & kPartial) && !occupied) {
    // Another sensor sees through part of the cell while a camera sees it partly hidden and
    // cannot tell whether a ray ends in it (a silhouette rim, a limb seen by one camera only):
    // not proven free, a free cell turns unknown. (An occupied one is cleared as before: a
    // person walking away leaves no trail.)
    occ = std::max(occ, kPrior);
    know = 1.0f;
  } else if (clear) {
    occ = std::max(0.0f, occ - rule.miss_decrement);
    know = 1.0f;
  } else {
    const float loss = (obs & kPartial) ? std::max(rule.loss, rule.partial_loss) : rule.loss;
    know = std::max(0.0f, know - loss);
  }
  CellLabel label;
  if (robot) {
    occ = kPrior;
    know = 1.0f;
    label = CellLabel::kRobot;
  } else if (know < rule.knowledge_threshold) {
    label = CellLabel::kUnknown;
  } else if (occ >= rule.occupied_threshold) {
    label = CellLabel::kObstacle;
  } else if (occ <= rule.free_threshold) {
    label = CellLabel::kFree;
  } else {
    label = CellLabel::kUnknown;
  }
  s.occupancy = occ;
  s.knowledge = know;
  return label;
}

/// Step over cells [0, n) at once (four at a time where SSE2 is there; the same values as
/// Step): cell i with `flags[i] & background_bit` gets label background and keeps its state;
/// else its state is stepped with robot = `flags[i] & robot_bit` and its label written.
void StepCells(std::size_t n, const std::uint8_t* obs, const std::uint8_t* flags,
               std::uint8_t background_bit, std::uint8_t robot_bit, const Rule& rule,
               float* occupancy, float* knowledge, std::uint8_t* labels);

/// Appends to `out` the cells whose label differs between `before` and `after` (same size), in
/// cell order, with their new label.
void AppendChanges(std::span<const std::uint8_t> before, std::span<const std::uint8_t> after,
                   std::vector<CellChange>* out);

}  // namespace ilot::perception::cell
