// The semantic 3-D occupancy grid of digest §2, updated by cell-centric projection.
//   SemanticGrid grid(grid::WorkspaceGrid::Thesis(origin_0));
//   int cam = grid.AddCamera(camera);           // precomputes every cell's footprint
//   grid.SetBackground(cells);                  // once; background is never cleared
//   absl::StatusOr<GridUpdate> up = grid.Update(frame);  // label changes + people
//
// Per frame: each depth image becomes a min/max depth pyramid; every cell visible from a
// camera reads the 2x2 window covering its footprint (delta = f r / z) once, plus the depth c
// of its centre pixel:
//   z - h <= c <= z + h  or  z - h <= min <= z + h  -> a ray ends in the cell: hit
//   else min > z + h + margin  or  c > z + h + margin -> rays pass the cell: miss, unless a ray
//                              of the rim (the box holding the image of the whole cell, its
//                              circumscribed sphere) ends in [z - h, z + h]: a surface cutting a
//                              corner of the cell. Then it is a (weak) hit, never free.
//   else min < z - h <= max -> partly hidden, cannot tell: knowledge drops by
//                              partial_knowledge_loss (so it turns unknown, never stays free);
//                              another sensor's miss does not keep it free either (it turns
//                              unknown: a surface may lie in its hidden part); but when every
//                              nearer return lies on the robot itself (its fixed body, the
//                              surface of its arm), the cell is just not observed by this camera
//   otherwise                                       -> hidden: not observed (knowledge ages)
// Hits win over misses across sensors (cell_update.h: the per-cell state machine). The window is up
// to 2x the footprint, so surfaces seen at grazing angles thicken by about a cell toward the camera
// (conservative: a silhouette rim is never cleared); background near-surface cells should be part
// of the background. with h = hit_half_depth_factor * a. LiDAR beams mark cells before the return
// free and the return cell occupied. Robot volumes (inflated by robot_margin_m) are labelled robot,
// never obstacle. People from leg detection seed a region growing through contiguous obstacle cells
// inside each person's reach cylinder; then hit cells of the robot volumes (any person) and of
// the background margin (tracked people) next to a person's cells become theirs: a cell both
// robot and human is human. Not thread-safe: one Update at a time (which itself runs the camera
// and cell passes on GridParams::threads threads).
#pragma once
#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <optional>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "ilot/grid/workspace_grid.h"
#include "ilot/perception/depth_pyramid.h"
#include "ilot/perception/people.h"
#include "ilot/perception/types.h"

namespace ilot::perception {

struct GridParams {
  float footprint_radius_factor = 0.5f;  ///< r = factor * a; 0.5 inscribed .. 0.866
  float hit_half_depth_factor = 0.866f;  ///< h = factor * a
  float free_margin_m = 0.02f;           ///< extra range beyond z + h before a miss
  float min_depth_m = 0.1f;              ///< cells nearer than this to a camera are skipped
  float hit_increment = 0.7f;            ///< one hit turns a free cell occupied
  float miss_decrement = 0.5f;           ///< two misses turn an occupied cell free
  float occupied_threshold = 0.6f;       ///< occupancy >= this: occupied
  float free_threshold = 0.4f;           ///< occupancy <= this: free; in between: unknown
  float knowledge_threshold = 0.5f;
  float knowledge_loss_per_s = 1.0f;    ///< unobserved cells lose this much knowledge per second
  float partial_knowledge_loss = 0.6f;  ///< per frame, for partly hidden, ambiguous cells
  /// Cells whose centre lies within the robot's volumes inflated by this are robot (never
  /// obstacle: C-space treats them as free), unless a ray ends in them next to a person's cells
  /// (then they are human, see ClaimForPeople: a cell both robot and human is human). The margin
  /// covers the robot's own surface as the cameras see it: its cells thicken by about two cells
  /// toward a camera at grazing angles (2.5 cm cells: 5-7.5 cm), and depth noise; measured on
  /// scara-table (ilot-bench scenarios), 0.05 m labels 30 % of the seen robot cells obstacle or
  /// human instead of robot (robot recall 0.91 -> 0.70), 0.035 m 72 %. Tight, because the
  /// volumes themselves are (scenario::RobotCapsules: the collision shapes, boxes as 1-4 capsules
  /// that stick out by at most their radius). 0.10 since the blockers bench (`ilot-bench
  /// blockers`): at 0.08 the arm's own surface returns 8-9 cm from its volumes (1-3 cells) put
  /// baxter-table's start and stations in C-space collision; at 0.10 none.
  double robot_margin_m = 0.10;
  double person_seed_radius_m = 0.3;
  /// A tracked person with at least this many fresh (not prior-obstacle) cells in the seed disc
  /// at least person_support_min_height_m above the floor (a torso, a head: not a cart) is
  /// supported by the cameras (PeopleTracker::Support): hidden legs do not drop them.
  int person_support_cells = 20;
  double person_support_min_height_m = 1.2;
  double person_reach_radius_m = 1.0;
  double person_height_m = 2.0;  ///< above the floor
  double floor_z_m = 0.0;        ///< the floor's height in the grid frame
  /// Region growing (beyond the seed disc) never enters cells that were obstacle while out of
  /// every person's reach: a person touching a parked cart or a box does not absorb it.
  bool grow_only_into_new_obstacles = true;
  /// Without a people sensor (no LiDAR, nobody can be tracked), what moves is taken for a
  /// person: obstacle cells that appeared less than this many seconds ago are labelled human
  /// (person id -1; an operator's hands over a table, or a part they just put down). 0 = off;
  /// < 0 = automatic: 5 s when no LiDAR is registered, else off. Obstacles present during the
  /// first new_obstacle_warmup_s of the grid are static.
  double new_obstacles_human_s = -1.0;
  double new_obstacle_warmup_s = 1.0;
  /// Threads of the camera pass and the per-cell pass (<= 0: all cores); any count gives the
  /// same grid.
  int threads = 2;
  LegDetectorParams legs;
  TrackerParams tracker;
};

struct Rgb8 {
  std::uint8_t r = 0, g = 0, b = 0;
};

class SemanticGrid {
 public:
  explicit SemanticGrid(
      grid::WorkspaceGrid spec = grid::WorkspaceGrid::Thesis(Eigen::Vector3d::Zero()),
      GridParams params = {});
  ~SemanticGrid();
  SemanticGrid(const SemanticGrid&) = delete;
  SemanticGrid& operator=(const SemanticGrid&) = delete;

  /// Registers a static camera; precomputes each cell's projection. Returns its id.
  int AddCamera(const PinholeCamera& camera);
  int AddLidar(const PlanarLidar& lidar);

  /// Marks cells as immutable background. @pre called at most once, before Update;
  /// returns FailedPrecondition otherwise, InvalidArgument for an out-of-range index.
  /// `margin` (optional, a subset of `cells`): the background cells that only pad a solid (the
  /// inflation for surfaces that thicken at grazing angles); a person's cells extend into them
  /// where a ray ends there (a hand on a table is human, not background).
  absl::Status SetBackground(const std::vector<std::uint32_t>& cells,
                             const std::vector<std::uint32_t>& margin = {});
  /// Once, before the first update: cells of the robot's own fixed body (its base column, the
  /// torso or pedestal it is mounted on), labelled robot at every update like the volumes of
  /// FrameInput::robot_W. @returns InvalidArgument for a cell out of range or one that is
  /// background, FailedPrecondition after the first update.
  absl::Status SetFixedRobot(const std::vector<std::uint32_t>& cells);

  /// Fuses one set of frames. Returns InvalidArgument (grid untouched) for an unknown
  /// sensor id, a camera given twice, a wrong image/scan size, non-finite robot volumes, or a
  /// timestamp older than the previous update.
  absl::StatusOr<GridUpdate> Update(const FrameInput& frame);

  const grid::WorkspaceGrid& spec() const { return spec_; }
  const GridParams& params() const { return params_; }
  CellLabel label(std::uint32_t cell) const { return static_cast<CellLabel>(labels_[cell]); }
  float occupancy(std::uint32_t cell) const { return occ_[cell]; }
  float knowledge(std::uint32_t cell) const { return know_[cell]; }
  Rgb8 colour(std::uint32_t cell) const { return colour_[cell]; }
  /// Id of the person a human cell belongs to, -1 otherwise.
  int person_of(std::uint32_t cell) const;
  /// Full snapshot of the labels.
  std::vector<CellLabel> Labels() const;
  std::size_t Count(CellLabel label) const;
  const std::vector<TrackedPerson>& people() const { return people_; }
  const std::vector<Eigen::Vector2d>& last_legs_W() const { return detector_.last_legs(); }

  /// The checks of Update: OK when `frame` would be accepted (see Update), without touching the
  /// grid.
  absl::Status Validate(const FrameInput& frame) const;
  /// The leg veto of the people detector: true when a leg candidate at p_W lies on a robot cell
  /// of the last update, or on background anywhere in its column up to 0.8 m above it (table
  /// legs and machine feet, also when the scan plane lies below the grid).
  bool VetoesLeg(const Eigen::Vector3d& p_W) const;

 private:
  struct CameraState;
  void PrepareCamera(CameraState& cam, const DepthFrame& frame);
  void FuseCamera(CameraState& cam, std::size_t shard);
  void ResolvePartial(CameraState& cam, std::size_t shard);
  /// Once, at the first update: each camera's image of the fixed robot (CameraState).
  void PrepareStaticOcclusion();
  /// p_W within free_margin_m of this frame's robot volumes (FrameInput::robot_W, no margin).
  bool OnRobotSurface(const Eigen::Vector3d& p_W) const;
  /// The returns of pixels [u0, u1] x [v0, v1] nearer than `lo` (the cell's near face): 0 none,
  /// 1 all on the fixed robot or on the surface of this frame's robot volumes (the cell is
  /// partly hidden by the robot only), 2 some elsewhere.
  int OccludedByStaticOrRobot(const CameraState& cam, int u0, int u1, int v0, int v1,
                              float lo) const;
  /// Every camera of the frame into obs_ (pyramids, then shards of disjoint cells).
  void FuseCameras(const FrameInput& frame);
  void FuseLidar(const PlanarLidar& lidar, std::span<const float> ranges_m);
  /// Every LiDAR of the frame into obs_.
  void FuseLidars(const FrameInput& frame);
  /// The leg detections of every LiDAR of the frame (VetoesLeg applied).
  std::vector<LegDetection> DetectLegs(const FrameInput& frame) const;
  void MarkRobot(const std::vector<Capsule>& robot_W);
  /// FrameInput::robot_cspace_W: cells of those volumes whose base label is unknown become robot.
  void LabelRobotShadow(const std::vector<Capsule>& robot_cspace_W);
  /// Flags the robot cells a person's cells may claim this update (ClaimForPeople): only those
  /// are scanned for the rays that end in them.
  void MarkClaimable();
  /// reach_col_: the (i, j) columns within some person's reach (people of the last update).
  void MarkReachColumns();
  /// The per-cell state machine (cell::Step) over every cell: occ_, know_, next_labels_ (base
  /// labels) and the prior-obstacle flags.
  void UpdateCells(float dt_s);
  void LabelHumans();
  void LabelNewObstaclesHuman(std::int64_t stamp_ns);
  /// Cells a ray ends in this frame, inside the robot volumes or the background margin, next to
  /// a person's cells (up to robot_margin_m + 2 cells deep) become that person's: a cell both
  /// robot and human is human, a hand on a table is human. Robot cells partly hidden (by a hand)
  /// are scanned over their rim for such a ray, so a hand on the robot is all human.
  void ClaimForPeople();
  double NewObstacleWindowS() const;
  /// How many cells deep claims reach into the robot volumes: robot_margin_m + 2 cells.
  int ClaimRounds() const;

  grid::WorkspaceGrid spec_;
  GridParams params_;
  std::vector<float> occ_, know_;
  std::vector<std::uint8_t> labels_, next_labels_;
  std::vector<std::uint8_t> obs_;    // per frame: bit 0 miss, bit 1 hit, bit 2 partial
  std::vector<std::uint8_t> flags_;  // bit 0 background, bit 1 robot (this frame), bit 2
                                     // obstacle since out of every person's reach, bit 3
                                     // robot cell a person may claim (this frame)
  std::vector<float> hit_z_;         // nearest camera z of this frame's hit (colour)
  std::vector<Rgb8> colour_;
  std::vector<std::uint8_t> reach_col_;  // per (i, j) column: within a person's reach
  std::vector<std::uint32_t> robot_cells_;
  std::vector<Capsule> robot_volumes_;     ///< this frame's FrameInput::robot_W
  std::vector<std::uint8_t> fixed_robot_;  ///< 1: SetFixedRobot's cells (empty: none)
  std::vector<std::uint32_t> background_margin_;
  std::vector<std::uint32_t> visit_stamp_;
  std::uint32_t stamp_counter_ = 0;
  std::vector<std::pair<std::uint32_t, int>> human_owner_;  // sorted (cell, person id)
  std::vector<std::unique_ptr<CameraState>> cameras_;
  std::vector<PlanarLidar> lidars_;
  LegDetector detector_;
  PeopleTracker tracker_;
  std::vector<TrackedPerson> people_;
  bool background_set_ = false;
  bool updated_ = false;
  std::int64_t last_stamp_ns_ = 0;
  std::int64_t first_stamp_ns_ = 0;
  std::vector<float> appeared_s_;  // new_obstacles_human_s: when a cell last became occupied
};

}  // namespace ilot::perception
