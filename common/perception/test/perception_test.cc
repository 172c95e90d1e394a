#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <random>

#include "ilot/perception/cell_update.h"
#include "ilot/perception/depth_pyramid.h"
#include "ilot/perception/grid_export.h"
#include "ilot/perception/people.h"
#include "ilot/perception/semantic_grid.h"
#include "ilot/sim/human.h"
#include "ilot/sim/scene.h"
#include "ilot/sim/sensors.h"

namespace ilot::perception {
namespace {

using sim::Label;

Eigen::Isometry3d LookAt(const Eigen::Vector3d& eye, const Eigen::Vector3d& target) {
  return *ilot::sim::CameraLookAt(eye, target);
}

Eigen::Isometry3d At(double x, double y, double z) {
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.translation() = Eigen::Vector3d(x, y, z);
  return X;
}

/// A small cell: floor and back wall (background), one camera above, one LiDAR at 21 cm.
struct Rig {
  grid::WorkspaceGrid spec = grid::WorkspaceGrid::Thesis({0.0, -1.0125, 0.0});
  sim::Scene base;
  std::vector<sim::DepthCamera> cams;
  std::vector<sim::Lidar> lidars;
  std::unique_ptr<SemanticGrid> grid;
  std::int64_t stamp_ns = 0;

  explicit Rig(bool two_cameras = false, int threads = 2, GridParams params = {}) {
    base.AddBox(At(1.0, 0.0, -0.05), {3.0, 3.0, 0.05}, Label::kBackground, {120, 120, 120});
    base.AddBox(At(2.2, 0.0, 1.0), {0.1, 3.0, 1.0}, Label::kBackground, {200, 200, 180});
    sim::PinholeIntrinsics K{262.5, 262.5, 159.5, 119.5, 320, 240};
    std::vector<Eigen::Isometry3d> poses{LookAt({-0.4, 0.0, 1.7}, {1.2, 0.0, 0.2})};
    if (two_cameras) poses.push_back(LookAt({-0.3, 0.9, 1.9}, {1.2, -0.1, 0.4}));
    std::uint64_t seed = 11;
    for (const auto& X_WC : poses) {
      cams.emplace_back(sim::DepthCameraConfig{.K = K,
                                               .X_WC = X_WC,
                                               .max_range_m = 6.0,
                                               .noise_stddev_m = 0.004,
                                               .dropout_probability = 0.01,
                                               .seed = seed++});
    }
    lidars.emplace_back(
        sim::LidarConfig{.X_WL = At(0.05, 0.0, 0.21), .noise_stddev_m = 0.005, .seed = 99});
    params.threads = threads;
    MakeGrid(params);
  }

  /// A fresh grid over `spec` with the rig's sensors (the LiDAR dropped when `lidar` is false).
  void MakeGrid(const GridParams& params = {}, bool lidar = true) {
    grid = std::make_unique<SemanticGrid>(spec, params);
    for (const auto& cam : cams) {
      const auto& K = cam.config().K;
      grid->AddCamera({K.fx, K.fy, K.cu, K.cv, K.width, K.height, cam.config().X_WC, 6.0});
    }
    if (!lidar) lidars.clear();
    for (const auto& l : lidars) {
      const auto& lc = l.config();
      grid->AddLidar(
          {lc.X_WL, lc.angle_min_rad, lc.angle_increment_rad, lc.num_beams(), lc.max_range_m});
    }
  }

  // Background primitives grown by 2.6 cells: surfaces seen at grazing angles thicken by up
  // to two cells toward the camera (see semantic_grid.h).
  void LoadBackground(const sim::Scene& scene) {
    std::vector<std::uint32_t> cells;
    for (std::uint32_t c = 0; c < spec.Cells(); ++c) {
      if (scene.FindContaining(spec.Center(c), Label::kBackground, 2.6 * spec.cell_m) >= 0) {
        cells.push_back(c);
      }
    }
    ASSERT_TRUE(grid->SetBackground(cells).ok());
  }

  /// One frame of every sensor; the LiDAR sees `lidar_scene` if given (legs hidden).
  GridUpdate Step(const sim::Scene& scene, double dt_s = 0.1,
                  const std::vector<Capsule>& robot = {}, const sim::Scene* lidar_scene = nullptr,
                  const std::vector<Capsule>& robot_cspace = {}) {
    std::vector<sim::DepthImage> depth;
    for (auto& c : cams) depth.push_back(c.Render(scene));
    std::vector<sim::LidarScan> scans;
    for (auto& l : lidars) scans.push_back(l.Render(lidar_scene ? *lidar_scene : scene));
    FrameInput in;
    in.stamp_ns = stamp_ns;
    stamp_ns += static_cast<std::int64_t>(dt_s * 1e9);
    for (std::size_t i = 0; i < depth.size(); ++i) {
      in.depth.push_back({static_cast<int>(i), depth[i].depth_m, nullptr});
    }
    for (std::size_t i = 0; i < scans.size(); ++i) {
      in.lidar.push_back({static_cast<int>(i), scans[i].ranges_m});
    }
    in.robot_W = robot;
    in.robot_cspace_W = robot_cspace;
    absl::StatusOr<GridUpdate> up = grid->Update(in);
    EXPECT_TRUE(up.ok()) << up.status();
    return up.ok() ? *up : GridUpdate{};
  }

  CellLabel At3(double x, double y, double z) const { return grid->label(*spec.CellOf({x, y, z})); }
};

TEST(CellStep, StepCellsEqualsStepBitForBit) {
  // Every observation byte, robot and background flags, states on and around the thresholds.
  const cell::Rule rule{.loss = 0.07f};
  std::mt19937 rng(13);
  const float levels[] = {0.0f, 0.1f, 0.3f, 0.4f, 0.5f, 0.6f, 0.8f, 1.0f};
  const std::size_t n = 64 * 4 * 8 * 8 + 3;  // a tail that is not a multiple of four
  std::vector<std::uint8_t> obs(n), flags(n), labels(n);
  std::vector<float> occ(n), know(n);
  for (std::size_t i = 0; i < n; ++i) {
    obs[i] = static_cast<std::uint8_t>(i % 64);
    flags[i] = static_cast<std::uint8_t>((i / 64) % 4);  // bit 0 background, bit 1 robot
    occ[i] = levels[(i / 256) % 8] + (rng() % 3 == 0 ? 0.05f : 0.0f);
    know[i] = levels[(i / 2048 + i) % 8];
  }
  std::vector<float> occ_ref = occ, know_ref = know;
  cell::StepCells(n, obs.data(), flags.data(), 1, 2, rule, occ.data(), know.data(), labels.data());
  for (std::size_t i = 0; i < n; ++i) {
    CellLabel want = CellLabel::kBackground;
    if (!(flags[i] & 1)) {
      cell::State st{occ_ref[i], know_ref[i]};
      want = cell::Step(obs[i], (flags[i] & 2) != 0, rule, st);
      occ_ref[i] = st.occupancy;
      know_ref[i] = st.knowledge;
    }
    ASSERT_EQ(static_cast<CellLabel>(labels[i]), want) << i;
    ASSERT_EQ(std::memcmp(&occ[i], &occ_ref[i], sizeof(float)), 0) << i;
    ASSERT_EQ(std::memcmp(&know[i], &know_ref[i], sizeof(float)), 0) << i;
  }
}

TEST(MinMaxPyramid, WindowCoversFootprintAndIsExact) {
  const int w = 97, h = 61;
  std::vector<float> depth(w * h);
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> d(0.5f, 5.0f);
  for (float& z : depth) z = (rng() % 10 == 0) ? 0.0f : d(rng);
  MinMaxPyramid dut(w, h);
  dut.Build(depth.data());
  for (int trial = 0; trial < 500; ++trial) {
    const int u0 = static_cast<int>(rng() % w), v0 = static_cast<int>(rng() % h);
    const int u1 = std::min(w - 1, u0 + static_cast<int>(rng() % 40));
    const int v1 = std::min(h - 1, v0 + static_cast<int>(rng() % 40));
    const auto ref = dut.WindowFor(u0, u1, v0, v1);
    const int s = 1 << ref.level;
    // The window's pixel region must contain the footprint...
    ASSERT_LE(ref.x0 * s, u0);
    ASSERT_LE(ref.y0 * s, v0);
    ASSERT_GE((ref.x0 + 2) * s - 1, u1);
    ASSERT_GE((ref.y0 + 2) * s - 1, v1);
    // ... and its min/max are exactly those of that region.
    float mn = INFINITY, mx = -INFINITY;
    for (int v = ref.y0 * s; v < std::min(h, (ref.y0 + 2) * s); ++v) {
      for (int u = ref.x0 * s; u < std::min(w, (ref.x0 + 2) * s); ++u) {
        const float z = depth[v * w + u];
        if (z > 0) mn = std::min(mn, z), mx = std::max(mx, z);
      }
    }
    const MinMax mm = dut.window(ref.level, ref.x0, ref.y0);
    ASSERT_EQ(mm.min_m, mn);
    ASSERT_EQ(mm.max_m, mx);
  }
}

TEST(MinMaxPyramid, TexelsFromDepthEqualTexelsFromLevelZero) {
  // The vectorised level-1 pass (level 0 not kept) against the scalar one, odd sizes, holes,
  // infinities and NaNs.
  for (const auto& [w, h] : {std::pair{97, 61}, std::pair{640, 480}, std::pair{9, 3}}) {
    std::vector<float> depth(static_cast<std::size_t>(w) * h);
    std::mt19937 rng(w);
    std::uniform_real_distribution<float> d(0.3f, 6.0f);
    for (float& z : depth) {
      const unsigned r = rng() % 40;
      z = r == 0 ? 0.0f : r == 1 ? INFINITY : r == 2 ? NAN : r == 3 ? -1.0f : d(rng);
    }
    MinMaxPyramid all(w, h), sparse(w, h);
    all.Build(depth.data());
    sparse.Build(depth.data(), 1u << 2);
    for (std::size_t l = 1; l < all.levels().size(); ++l) {
      const MinMaxPyramid::Level& lv = all.levels()[l];
      for (int y = 0; y < lv.height; ++y) {
        for (int x = 0; x < lv.width; ++x) {
          const MinMax a = all.texel(static_cast<int>(l), x, y);
          const MinMax b = sparse.texel(static_cast<int>(l), x, y);
          ASSERT_EQ(a.min_m, b.min_m) << w << " level " << l << " " << x << "," << y;
          ASSERT_EQ(a.max_m, b.max_m) << w << " level " << l << " " << x << "," << y;
        }
      }
    }
  }
}

TEST(MinMaxPyramid, AnyInRangeMatchesBruteForce) {
  const int w = 97, h = 61;
  std::vector<float> depth(w * h);
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> d(0.5f, 5.0f);
  for (float& z : depth) z = (rng() % 10 == 0) ? 0.0f : d(rng);
  MinMaxPyramid dut(w, h);
  dut.Build(depth.data(), 1u << 3);  // level 0 of the mip not kept
  int found = 0;
  for (int trial = 0; trial < 2000; ++trial) {
    const int u0 = static_cast<int>(rng() % w), v0 = static_cast<int>(rng() % h);
    const int u1 = std::min(w - 1, u0 + static_cast<int>(rng() % 12));
    const int v1 = std::min(h - 1, v0 + static_cast<int>(rng() % 12));
    const float lo = d(rng), hi = lo + 0.02f;
    bool want = false;
    for (int v = v0; v <= v1; ++v) {
      for (int u = u0; u <= u1; ++u) want |= depth[v * w + u] >= lo && depth[v * w + u] <= hi;
    }
    ASSERT_EQ(dut.AnyInRange(depth.data(), u0, u1, v0, v1, lo, hi), want) << trial;
    found += want;
  }
  EXPECT_GT(found, 100);  // both outcomes exercised
}

TEST(MinMaxPyramid, CoverHoldsTheBoxWithinOnePixelOfItsLongerSide) {
  // Smooth depth with steps and holes: most covers decide a range query on their own.
  const int w = 101, h = 67;
  std::vector<float> depth(w * h);
  std::mt19937 rng(9);
  for (int v = 0; v < h; ++v) {
    for (int u = 0; u < w; ++u) {
      const float z = 1.0f + 0.02f * static_cast<float>(v) + (u > 40 && v > 20 ? -0.4f : 0.0f);
      depth[v * w + u] = (rng() % 25 == 0) ? 0.0f : z;
    }
  }
  MinMaxPyramid dut(w, h);
  dut.Build(depth.data(), 0, 4);
  auto minmax = [&](int u0, int u1, int v0, int v1) {
    MinMax m{INFINITY, -INFINITY};
    for (int v = std::max(0, v0); v <= std::min(h - 1, v1); ++v) {
      for (int u = std::max(0, u0); u <= std::min(w - 1, u1); ++u) {
        const float z = depth[v * w + u];
        if (z > 0) m.min_m = std::min(m.min_m, z), m.max_m = std::max(m.max_m, z);
      }
    }
    return m;
  };
  int answered = 0;
  for (int trial = 0; trial < 3000; ++trial) {
    const int u0 = static_cast<int>(rng() % w), v0 = static_cast<int>(rng() % h);
    const int u1 = std::min(w - 1, u0 + static_cast<int>(rng() % 24));
    const int v1 = std::min(h - 1, v0 + static_cast<int>(rng() % 24));
    const std::optional<MinMax> c = dut.Cover(u0, u1, v0, v1);
    // Texels of 2 pixels, squares of 2^k <= 8 texels (4 levels): a longer side of up to 15
    // texels is answered, one of 16 or more is not.
    const int side = std::max(u1 / 2 - u0 / 2, v1 / 2 - v0 / 2) + 1;
    ASSERT_EQ(c.has_value(), side < 16) << trial;
    if (!c) continue;
    ++answered;
    // A superset of the box...
    const MinMax box = minmax(u0, u1, v0, v1);
    ASSERT_LE(c->min_m, box.min_m) << trial;
    ASSERT_GE(c->max_m, box.max_m) << trial;
    // ... inside the box grown by one pixel and squared up to twice its longer side.
    const int grow = 2 * std::max(u1 - u0, v1 - v0) + 2;
    const MinMax outer = minmax(u0 - 1, u0 + grow, v0 - 1, v0 + grow);
    ASSERT_GE(c->min_m, outer.min_m) << trial;
    ASSERT_LE(c->max_m, outer.max_m) << trial;
  }
  EXPECT_GT(answered, 1000);
}

TEST(MinMaxPyramid, AnyInRangeMatchesBruteForceOnSmoothDepth) {
  // Where the box cover decides most queries (a plane with a step and holes).
  const int w = 97, h = 61;
  std::vector<float> depth(w * h);
  std::mt19937 rng(11);
  for (int v = 0; v < h; ++v) {
    for (int u = 0; u < w; ++u) {
      const float z = 2.0f + 0.01f * static_cast<float>(u + v) + (u > 50 ? -0.5f : 0.0f);
      depth[v * w + u] = (rng() % 20 == 0) ? 0.0f : z;
    }
  }
  MinMaxPyramid dut(w, h);
  dut.Build(depth.data(), 1u << 3);
  std::uniform_real_distribution<float> d(1.4f, 3.6f);
  int found = 0;
  for (int trial = 0; trial < 3000; ++trial) {
    const int u0 = static_cast<int>(rng() % w), v0 = static_cast<int>(rng() % h);
    const int u1 = std::min(w - 1, u0 + static_cast<int>(rng() % 30));
    const int v1 = std::min(h - 1, v0 + static_cast<int>(rng() % 30));
    const float lo = d(rng), hi = lo + 0.03f;
    bool want = false;
    for (int v = v0; v <= v1; ++v) {
      for (int u = u0; u <= u1; ++u) want |= depth[v * w + u] >= lo && depth[v * w + u] <= hi;
    }
    ASSERT_EQ(dut.AnyInRange(depth.data(), u0, u1, v0, v1, lo, hi), want) << trial;
    found += want;
  }
  EXPECT_GT(found, 300);
  EXPECT_LT(found, 2700);
}

// FrameInput::robot_cspace_W (the robot as its C-space sees it at its C-cell): the unknown cells
// inside (the box's hidden inside and shadow here) are the robot's own shadow, labelled robot;
// seen cells inside keep their label (the box's faces stay obstacle, free air stays free).
TEST(SemanticGrid, UnknownCellsOfTheRobotsCSpaceVolumeAreRobot) {
  Rig rig;
  sim::Scene scene = rig.base;
  rig.LoadBackground(scene);
  scene.AddBox(At(1.0, 0.3, 0.15), {0.15, 0.15, 0.15}, Label::kObstacle, {200, 40, 40});
  const std::vector<Capsule> volume = {Capsule{{0.9, 0.3, 0.15}, {1.4, 0.3, 0.15}, 0.2}};
  for (int f = 0; f < 3; ++f) rig.Step(scene, 0.1, {}, nullptr, volume);
  EXPECT_EQ(rig.At3(1.0, 0.3, 0.1), CellLabel::kRobot);       // inside the box: unknown before
  EXPECT_EQ(rig.At3(1.25, 0.3, 0.1), CellLabel::kRobot);      // in its shadow: unknown before
  EXPECT_EQ(rig.At3(0.86, 0.3, 0.15), CellLabel::kObstacle);  // a face: seen, kept
  EXPECT_EQ(rig.At3(1.0, 0.3, 0.29), CellLabel::kObstacle);
  // Outside the volume nothing changes; without it the shadow is unknown again.
  EXPECT_EQ(rig.At3(1.0, 0.3, 0.45), CellLabel::kFree);
  rig.Step(scene);
  EXPECT_EQ(rig.At3(1.25, 0.3, 0.1), CellLabel::kUnknown);
  FrameInput bad;
  bad.robot_cspace_W = {Capsule{{1, 0, 0}, Eigen::Vector3d(std::nan(""), 0, 0), 0.1}};
  EXPECT_EQ(rig.grid->Validate(bad).code(), absl::StatusCode::kInvalidArgument);
}

// A cell that one camera sees partly hidden by the robot's arm only, and the other camera sees
// through, is free (the arm is no unknown thing in front of it); partly hidden by anything else
// (a box of the same shape that is not the robot) it turns unknown as before.
TEST(SemanticGrid, PartlyHiddenByTheArmOnlyIsNotPartlyHidden) {
  auto count = [](bool as_robot) {
    Rig rig(/*two_cameras=*/true);
    sim::Scene scene = rig.base;
    rig.LoadBackground(scene);
    // A thin horizontal bar high in front of camera 0, hiding cells behind it in part.
    const Capsule bar{{0.45, -0.4, 1.2}, {0.45, 0.4, 1.2}, 0.04};
    scene.AddCapsule(bar.a_W, bar.b_W, bar.radius_m, as_robot ? Label::kRobot : Label::kObstacle,
                     {200, 30, 30});
    for (int f = 0; f < 4; ++f)
      rig.Step(scene, 0.1, as_robot ? std::vector<Capsule>{bar} : std::vector<Capsule>{});
    std::size_t unknown = 0;
    // Cells well away from the bar (beyond its robot margin), down the line of sight.
    for (std::uint32_t c = 0; c < rig.spec.Cells(); ++c) {
      const Eigen::Vector3d p = rig.spec.Center(c);
      if (p.z() < 0.5 || p.z() > 1.1 || p.x() < 0.6 || p.x() > 1.2 || std::abs(p.y()) > 0.3)
        continue;
      unknown += rig.grid->label(c) == CellLabel::kUnknown;
    }
    return unknown;
  };
  const std::size_t robot = count(true), other = count(false);
  EXPECT_GT(other, 20u) << "the bar hides some cells in part";
  EXPECT_LT(robot, other / 2) << "robot " << robot << " other " << other;
}

TEST(SemanticGrid, BoxObstacleFreeAirAndHiddenSpace) {
  Rig rig;
  sim::Scene scene = rig.base;
  rig.LoadBackground(scene);
  scene.AddBox(At(1.0, 0.3, 0.15), {0.15, 0.15, 0.15}, Label::kObstacle, {200, 40, 40});
  for (int f = 0; f < 3; ++f) rig.Step(scene);
  EXPECT_EQ(rig.At3(1.0, 0.3, 0.29), CellLabel::kObstacle);   // top face
  EXPECT_EQ(rig.At3(0.86, 0.3, 0.15), CellLabel::kObstacle);  // front face
  EXPECT_EQ(rig.At3(1.5, -0.3, 0.5), CellLabel::kFree);       // air in front of the wall
  EXPECT_EQ(rig.At3(1.0, -0.5, 0.2), CellLabel::kFree);
  EXPECT_EQ(rig.At3(1.0, 0.3, 0.1), CellLabel::kUnknown);      // inside the box
  EXPECT_EQ(rig.At3(1.25, 0.3, 0.1), CellLabel::kUnknown);     // in its shadow
  EXPECT_EQ(rig.At3(1.5, 0.0, 0.01), CellLabel::kBackground);  // floor
  // Every obstacle cell is on or next to the box.
  std::size_t obstacles = 0, near_box = 0;
  for (std::uint32_t c = 0; c < rig.spec.Cells(); ++c) {
    if (rig.grid->label(c) != CellLabel::kObstacle) continue;
    ++obstacles;
    if (scene.FindContaining(rig.spec.Center(c), Label::kObstacle, 0.06) >= 0) ++near_box;
  }
  EXPECT_GT(obstacles, 300u);
  EXPECT_GE(static_cast<double>(near_box), 0.98 * static_cast<double>(obstacles));
}

TEST(SemanticGrid, OccludedSpaceReturnsToUnknownAfterAging) {
  Rig rig;
  rig.LoadBackground(rig.base);
  for (int f = 0; f < 3; ++f) rig.Step(rig.base);
  const Eigen::Vector3d hidden(1.25, 0.3, 0.1);
  EXPECT_EQ(rig.At3(hidden.x(), hidden.y(), hidden.z()), CellLabel::kFree);
  sim::Scene scene = rig.base;
  scene.AddBox(At(1.0, 0.3, 0.15), {0.15, 0.15, 0.15}, Label::kObstacle, {200, 40, 40});
  for (int f = 0; f < 3; ++f) rig.Step(scene);  // 0.3 s hidden: still remembered as free
  EXPECT_EQ(rig.At3(hidden.x(), hidden.y(), hidden.z()), CellLabel::kFree);
  for (int f = 0; f < 5; ++f) rig.Step(scene);  // > 0.5 s: knowledge below threshold
  EXPECT_EQ(rig.At3(hidden.x(), hidden.y(), hidden.z()), CellLabel::kUnknown);
  EXPECT_LT(rig.grid->knowledge(*rig.spec.CellOf(hidden)), 0.5f);
  // Removing the box makes it free again at once.
  rig.Step(rig.base);
  EXPECT_EQ(rig.At3(hidden.x(), hidden.y(), hidden.z()), CellLabel::kFree);
}

TEST(CellStep, HitWinsRobotIsRobotMissesClear) {
  const cell::Rule rule;
  cell::State s{0.0f, 1.0f};
  EXPECT_EQ(cell::Step(cell::kHit | cell::kStrongHit | cell::kMiss, false, rule, s),
            CellLabel::kObstacle);
  EXPECT_EQ(cell::Step(cell::kHit, true, rule, s), CellLabel::kRobot);
  EXPECT_FLOAT_EQ(s.occupancy, cell::kPrior);
  s = {1.0f, 1.0f};
  EXPECT_EQ(cell::Step(cell::kMiss, false, rule, s), CellLabel::kUnknown);  // 0.5
  EXPECT_EQ(cell::Step(cell::kMiss, false, rule, s), CellLabel::kFree);
  // A LiDAR beam does not clear an occupied cell a camera sees partly.
  s = {1.0f, 1.0f};
  EXPECT_NE(cell::Step(cell::kLidarMiss | cell::kPartial, false, rule, s), CellLabel::kFree);
  EXPECT_FLOAT_EQ(s.occupancy, 1.0f);
}

// The baxter-table-wander case (ilot-bench perception, seen_human_cells_free_max 1): a person
// walks into free cells; one camera sees such a cell partly hidden (the ray that ends on the
// person is not provably inside its footprint), the other camera or the LiDAR sees through the
// rest of it. Before: stays free. Now: unknown. An occupied cell still clears (no trails).
TEST(CellStep, PartlyHiddenFreeCellTurnsUnknown) {
  const cell::Rule rule;
  for (const std::uint8_t clear : {cell::kMiss, cell::kWeakMiss, cell::kLidarMiss}) {
    cell::State s{0.0f, 1.0f};
    EXPECT_EQ(cell::Step(clear | cell::kPartial, false, rule, s), CellLabel::kUnknown)
        << int{clear};
    s = {0.0f, 1.0f};
    EXPECT_EQ(cell::Step(clear, false, rule, s), CellLabel::kFree) << int{clear};
  }
}

TEST(CellStep, AppendChangesEqualsTheNaiveDiff) {
  std::mt19937 rng(5);
  for (const std::size_t n : {0u, 7u, 8u, 1001u}) {
    std::vector<std::uint8_t> a(n), b(n);
    for (std::size_t i = 0; i < n; ++i) {
      a[i] = static_cast<std::uint8_t>(rng() % 6);
      b[i] = rng() % 10 == 0 ? static_cast<std::uint8_t>(rng() % 6) : a[i];
    }
    std::vector<CellChange> want, got;
    for (std::size_t i = 0; i < n; ++i) {
      if (a[i] != b[i]) want.push_back({static_cast<std::uint32_t>(i), CellLabel(b[i])});
    }
    cell::AppendChanges(a, b, &got);
    EXPECT_EQ(got, want) << n;
  }
}

TEST(SemanticGrid, ValidateAndLegVetoAreTheirOwnSteps) {
  Rig rig;
  rig.base.AddBox(At(1.5, 0.5, 0.35), {0.03, 0.03, 0.35}, Label::kBackground, {90, 90, 90});
  rig.LoadBackground(rig.base);
  FrameInput bad;
  bad.depth.push_back({3, {}, nullptr});
  EXPECT_EQ(rig.grid->Validate(bad).code(), absl::StatusCode::kInvalidArgument);
  EXPECT_TRUE(rig.grid->Validate(FrameInput{}).ok());
  EXPECT_TRUE(rig.grid->VetoesLeg({1.5, 0.5, 0.21})) << "a background leg";
  EXPECT_FALSE(rig.grid->VetoesLeg({1.5, -0.5, 0.21}));
}

// Cells where a noise-free camera ray ends on a person, by grid label.
std::array<std::size_t, 6> SeenHumanLabels(const Rig& rig, const sim::Scene& scene) {
  std::array<std::size_t, 6> out{};
  std::vector<std::uint8_t> done(rig.spec.Cells(), 0);
  for (const auto& cam : rig.cams) {
    sim::DepthImage truth;
    std::vector<int> prim;
    cam.RenderTruth(scene, &truth, &prim);
    const auto& K = cam.config().K;
    for (int v = 0; v < K.height; ++v) {
      for (int u = 0; u < K.width; ++u) {
        const int pi = prim[static_cast<std::size_t>(v) * K.width + u];
        if (pi < 0 || scene.primitives()[pi].label != Label::kHuman) continue;
        const double z = truth.at(u, v);
        const auto cell = rig.spec.CellOf(
            cam.config().X_WC * Eigen::Vector3d((u - K.cu) / K.fx * z, (v - K.cv) / K.fy * z, z));
        if (!cell || done[*cell]) continue;
        done[*cell] = 1;
        ++out[static_cast<std::size_t>(rig.grid->label(*cell))];
      }
    }
  }
  return out;
}

// A person stands with an arm in the robot's margin and beside a background block: the cells
// the cameras see on them are human, not robot or background (before: robot and background);
// the robot's own cells away from the person stay robot.
TEST(SemanticGrid, APersonNextToTheRobotOrTheBackgroundIsHuman) {
  Rig rig(/*two_cameras=*/true);
  rig.base.AddBox(At(1.6, -0.42, 0.5), {0.1, 0.1, 0.5}, Label::kBackground, {90, 90, 90});
  std::vector<std::uint32_t> bg, margin;
  for (std::uint32_t c = 0; c < rig.spec.Cells(); ++c) {
    const Eigen::Vector3d p = rig.spec.Center(c);
    if (rig.base.FindContaining(p, Label::kBackground, 2.6 * rig.spec.cell_m) < 0) continue;
    bg.push_back(c);
    if (rig.base.FindContaining(p, Label::kBackground, 0.87 * rig.spec.cell_m) < 0)
      margin.push_back(c);
  }
  ASSERT_TRUE(rig.grid->SetBackground(bg, margin).ok());
  const std::vector<Capsule> robot{{{1.6, 0.33, 0.6}, {1.6, 0.33, 1.6}, 0.06}};
  sim::Scene scene = rig.base;
  for (const auto& c : robot) scene.AddCapsule(c.a_W, c.b_W, c.radius_m, Label::kRobot, {});
  sim::AddHuman(&scene, {.position_W = {1.6, -0.1}, .heading_rad = M_PI}, 0, {40, 90, 200});
  std::array<std::size_t, 6> seen{};
  std::vector<std::uint8_t> in_margin(rig.spec.Cells(), 0);
  for (std::uint32_t c : margin) in_margin[c] = 1;
  for (int f = 0; f < 6; ++f) {
    const GridUpdate up = rig.Step(scene, 0.1, robot);
    if (up.people.empty()) continue;
    seen = SeenHumanLabels(rig, scene);
    // The scene exercises both: seen body cells inside the robot's volume with its margin (all
    // robot before) and in the background margin (all background before).
    std::size_t in_robot = 0, in_bg_margin = 0;
    for (std::uint32_t c = 0; c < rig.spec.Cells(); ++c) {
      if (rig.grid->label(c) != CellLabel::kHuman) continue;
      const Eigen::Vector3d p = rig.spec.Center(c);
      in_robot += scene.FindContaining(p, Label::kRobot, rig.grid->params().robot_margin_m) >= 0;
      in_bg_margin += in_margin[c];
    }
    EXPECT_GT(in_robot, 20u) << "frame " << f;
    EXPECT_GT(in_bg_margin, 100u) << "frame " << f;
    EXPECT_EQ(seen[static_cast<std::size_t>(CellLabel::kRobot)], 0u) << "frame " << f;
    EXPECT_EQ(seen[static_cast<std::size_t>(CellLabel::kFree)], 0u) << "frame " << f;
  }
  EXPECT_GT(seen[static_cast<std::size_t>(CellLabel::kHuman)], 500u);
  // Measured 70 of 1400 (5 %): body cells touching the block (within half a cell diagonal).
  EXPECT_LE(seen[static_cast<std::size_t>(CellLabel::kBackground)],
            seen[static_cast<std::size_t>(CellLabel::kHuman)] / 15);
  EXPECT_EQ(rig.At3(1.6, 0.33, 1.5), CellLabel::kRobot) << "the robot's top, away from the arm";
}

// The scara-table case (ilot-bench scenarios, 1.45 % of the seen human cells robot): without a
// LiDAR, an operator's forearm reaches over the arm of the robot, the hand inside the robot's
// volume inflated by robot_margin_m. Seen robot cells partly hidden by the hand were never
// scanned (their label is fixed), so no ray was known to end in them and ClaimForPeople, which
// takes hit robot cells next to a person's cells, left them robot. A cell both robot and human is
// human: none of the cells a ray ends in on the person is robot, while the arm away from the hand
// stays robot.
TEST(SemanticGrid, AHandOverTheRobotIsHumanNotRobot) {
  GridParams params;
  Rig rig(/*two_cameras=*/true);
  rig.MakeGrid(params, /*lidar=*/false);
  rig.LoadBackground(rig.base);
  const std::vector<Capsule> robot{{{1.0, 0.3, 0.0}, {1.0, 0.3, 0.8}, 0.08},
                                   {{1.0, 0.3, 0.8}, {1.6, 0.3, 0.8}, 0.05}};
  sim::Scene scene = rig.base;
  for (const auto& c : robot) scene.AddCapsule(c.a_W, c.b_W, c.radius_m, Label::kRobot, {});
  for (int f = 0; f < 15; ++f) rig.Step(scene, 0.1, robot);  // 1.5 s: past the warm-up
  std::size_t seen_human = 0, seen_robot = 0, human_in_margin = 0;
  for (int f = 0; f < 8; ++f) {
    sim::Scene with_arm = scene;
    const double reach = 0.01 * f;  // the hand moves over the arm
    with_arm.AddCapsule({1.95, -0.25, 0.97}, {1.42 - reach, 0.22, 0.92}, 0.035, Label::kHuman, {});
    with_arm.AddSphere({1.4 - reach, 0.28, 0.9}, 0.045, Label::kHuman, {});
    rig.Step(with_arm, 0.1, robot);
    const auto by_label = SeenHumanLabels(rig, with_arm);
    EXPECT_EQ(by_label[static_cast<std::size_t>(CellLabel::kRobot)], 0u) << "frame " << f;
    EXPECT_EQ(by_label[static_cast<std::size_t>(CellLabel::kFree)], 0u) << "frame " << f;
    seen_human += by_label[static_cast<std::size_t>(CellLabel::kHuman)];
    seen_robot += by_label[static_cast<std::size_t>(CellLabel::kRobot)];
    for (std::uint32_t c = 0; c < rig.spec.Cells(); ++c) {
      human_in_margin +=
          rig.grid->label(c) == CellLabel::kHuman &&
          with_arm.FindContaining(rig.spec.Center(c), Label::kRobot, params.robot_margin_m) >= 0;
    }
  }
  EXPECT_EQ(seen_robot, 0u);
  EXPECT_GT(seen_human, 400u);
  EXPECT_GT(human_in_margin, 80u) << "the hand reaches into the robot's margin";
  EXPECT_EQ(rig.At3(1.05, 0.3, 0.8), CellLabel::kRobot) << "the arm, away from the hand";
  EXPECT_EQ(rig.At3(1.0, 0.3, 0.4), CellLabel::kRobot) << "the column";
}

TEST(SemanticGrid, RobotCapsulesAreRobotNeverObstacle) {
  Rig rig;
  sim::Scene scene = rig.base;
  rig.LoadBackground(scene);
  const std::vector<Capsule> robot{{{0.3, 0.0, 0.0}, {0.3, 0.0, 0.9}, 0.12},
                                   {{0.3, 0.0, 0.9}, {0.8, 0.2, 0.7}, 0.06}};
  for (const auto& c : robot) scene.AddCapsule(c.a_W, c.b_W, c.radius_m, Label::kRobot, {});
  for (int f = 0; f < 3; ++f) rig.Step(scene, 0.1, robot);
  std::size_t robot_cells = 0;
  for (std::uint32_t c = 0; c < rig.spec.Cells(); ++c) {
    const Eigen::Vector3d p = rig.spec.Center(c);
    if (rig.grid->label(c) == CellLabel::kBackground) continue;  // floor wins
    const bool inside = scene.FindContaining(p, Label::kRobot, 0.0) >= 0;
    const bool near = scene.FindContaining(p, Label::kRobot, 0.04) >= 0;
    if (inside) {
      ASSERT_EQ(rig.grid->label(c), CellLabel::kRobot) << p.transpose();
    }
    if (near) {
      ASSERT_NE(rig.grid->label(c), CellLabel::kObstacle) << p.transpose();
    }
    robot_cells += rig.grid->label(c) == CellLabel::kRobot;
  }
  EXPECT_GT(robot_cells, 2000u);
  // The arm moves away: its old cells are no longer robot.
  const std::vector<Capsule> moved{robot[0], {{0.3, 0.0, 0.9}, {0.6, -0.5, 1.2}, 0.06}};
  sim::Scene scene2 = rig.base;
  for (const auto& c : moved) scene2.AddCapsule(c.a_W, c.b_W, c.radius_m, Label::kRobot, {});
  rig.Step(scene2, 0.1, moved);
  EXPECT_NE(rig.At3(0.8, 0.2, 0.7), CellLabel::kRobot);
  EXPECT_NE(rig.At3(0.8, 0.2, 0.7), CellLabel::kObstacle);
}

TEST(SemanticGrid, BackgroundIsLoadedOnceAndNeverCleared) {
  Rig rig;
  // A fake background block in mid-air: every camera ray passes through it.
  const std::uint32_t fake = *rig.spec.CellOf({1.2, 0.0, 0.6});
  ASSERT_TRUE(rig.grid->SetBackground({fake}).ok());
  EXPECT_EQ(rig.grid->SetBackground({fake}).code(), absl::StatusCode::kFailedPrecondition);
  for (int f = 0; f < 5; ++f) rig.Step(rig.base);
  EXPECT_EQ(rig.grid->label(fake), CellLabel::kBackground);
  EXPECT_EQ(rig.At3(1.2, 0.0, 0.65), CellLabel::kFree);  // its neighbour was cleared
  EXPECT_EQ(rig.grid->Count(CellLabel::kBackground), 1u);
}

TEST(SemanticGrid, ChangesEqualDiffOfSnapshots) {
  Rig rig(/*two_cameras=*/true);
  rig.LoadBackground(rig.base);
  sim::WalkWaypoints walk({{1.9, -0.8}, {1.5, 0.7}}, 1.0);
  std::vector<CellLabel> before = rig.grid->Labels();
  for (int f = 0; f < 8; ++f) {
    sim::Scene scene = rig.base;
    sim::AddHuman(&scene, walk.PoseAt(0.1 * f), 0, {40, 90, 200});
    if (f >= 4) scene.AddBox(At(0.8, -0.4, 0.2), {0.1, 0.1, 0.2}, Label::kObstacle, {});
    const GridUpdate up = rig.Step(scene);
    const std::vector<CellLabel> after = rig.grid->Labels();
    std::vector<CellChange> diff;
    for (std::uint32_t c = 0; c < after.size(); ++c) {
      if (after[c] != before[c]) diff.push_back({c, after[c]});
    }
    EXPECT_EQ(up.changes, diff) << "frame " << f;
    EXPECT_FALSE(diff.empty());
    before = after;
  }
}

TEST(SemanticGrid, AnyThreadCountGivesTheSameGrid) {
  Rig one(/*two_cameras=*/true, 1), three(/*two_cameras=*/true, 3);
  one.LoadBackground(one.base);
  three.LoadBackground(three.base);
  sim::WalkWaypoints walk({{1.9, -0.8}, {1.5, 0.7}}, 1.0);
  std::size_t changes = 0;
  for (int f = 0; f < 6; ++f) {
    sim::Scene scene = one.base;
    sim::AddHuman(&scene, walk.PoseAt(0.1 * f), 0, {40, 90, 200});
    const GridUpdate a = one.Step(scene), b = three.Step(scene);
    ASSERT_EQ(a.changes.size(), b.changes.size()) << "frame " << f;
    for (std::size_t i = 0; i < a.changes.size(); ++i) {
      ASSERT_EQ(a.changes[i].cell, b.changes[i].cell);
      ASSERT_EQ(a.changes[i].label, b.changes[i].label);
    }
    changes += a.changes.size();
    for (std::uint32_t c = 0; c < one.spec.Cells(); ++c) {
      ASSERT_EQ(one.grid->occupancy(c), three.grid->occupancy(c)) << "cell " << c;
      ASSERT_EQ(one.grid->knowledge(c), three.grid->knowledge(c)) << "cell " << c;
    }
  }
  EXPECT_GT(changes, 10000u);
}

TEST(SemanticGrid, WalkingPersonGetsHumanCellsWithStableId) {
  Rig rig(/*two_cameras=*/true);
  rig.LoadBackground(rig.base);
  sim::WalkWaypoints walk({{1.9, -0.8}, {1.5, 0.7}}, 1.0);
  std::optional<int> id;
  int frames_with_person = 0;
  for (int f = 0; f < 15; ++f) {
    sim::Scene scene = rig.base;
    const sim::HumanPose pose = walk.PoseAt(0.1 * f);
    sim::AddHuman(&scene, pose, 0, {40, 90, 200});
    const GridUpdate up = rig.Step(scene);
    if (f < 1) continue;  // a track needs two detections
    ASSERT_EQ(up.people.size(), 1u) << "frame " << f;
    const TrackedPerson& p = up.people[0];
    if (!id) id = p.id;
    EXPECT_EQ(p.id, *id);
    EXPECT_LT((p.position_W - pose.position_W).norm(), 0.15) << "frame " << f;
    ++frames_with_person;
    // Human cells: many, all on (or inside) the body, up to 3 cells of thickening and trail.
    std::size_t human = 0, on_body = 0;
    for (std::uint32_t c = 0; c < rig.spec.Cells(); ++c) {
      if (rig.grid->label(c) != CellLabel::kHuman) continue;
      ++human;
      EXPECT_EQ(rig.grid->person_of(c), *id);
      on_body += scene.FindContaining(rig.spec.Center(c), Label::kHuman, 0.075) >= 0;
    }
    EXPECT_GT(human, 400u) << "frame " << f;
    EXPECT_GE(static_cast<double>(on_body), 0.90 * static_cast<double>(human)) << "frame " << f;
    // Cells where a noise-free camera ray ends on the body (pixel-weighted): almost never
    // free (silhouette rims of moving limbs), mostly human. Measured: 92-95 % human,
    // <= 0.12 % free.
    std::size_t seen = 0, seen_free = 0, seen_human = 0;
    for (const auto& cam : rig.cams) {
      sim::DepthImage truth;
      std::vector<int> prim;
      cam.RenderTruth(scene, &truth, &prim);
      const auto& K = cam.config().K;
      for (int v = 0; v < K.height; ++v) {
        for (int u = 0; u < K.width; ++u) {
          const int pi = prim[static_cast<std::size_t>(v) * K.width + u];
          if (pi < 0 || scene.primitives()[pi].label != Label::kHuman) continue;
          const double z = truth.at(u, v);
          const Eigen::Vector3d p_W =
              cam.config().X_WC * Eigen::Vector3d((u - K.cu) / K.fx * z, (v - K.cv) / K.fy * z, z);
          const auto cell = rig.spec.CellOf(p_W);
          if (!cell || rig.grid->label(*cell) == CellLabel::kBackground) continue;  // feet
          ++seen;
          seen_free += rig.grid->label(*cell) == CellLabel::kFree;
          seen_human += rig.grid->label(*cell) == CellLabel::kHuman;
        }
      }
    }
    EXPECT_LE(static_cast<double>(seen_free), 2e-3 * static_cast<double>(seen)) << "frame " << f;
    EXPECT_GE(static_cast<double>(seen_human), 0.90 * static_cast<double>(seen)) << "frame " << f;
    EXPECT_EQ(static_cast<std::size_t>(p.human_cells), human);
  }
  EXPECT_EQ(frames_with_person, 14);
  EXPECT_GT(rig.grid->Count(CellLabel::kHuman), 0u);
}

// Cells where a noise-free camera ray ends on a person and the grid does not call background:
// (seen, free, human).
std::array<std::size_t, 3> SeenHumanCells(const Rig& rig, const sim::Scene& scene) {
  const auto by_label = SeenHumanLabels(rig, scene);
  std::size_t seen = 0;
  for (std::size_t l = 0; l < by_label.size(); ++l) {
    if (l != static_cast<std::size_t>(CellLabel::kBackground)) seen += by_label[l];
  }
  return {seen, by_label[static_cast<std::size_t>(CellLabel::kFree)],
          by_label[static_cast<std::size_t>(CellLabel::kHuman)]};
}

// A person walks in and reaches with both arms (thin limbs in front of the body, rays passing
// beside them, LiDAR beams between the legs): no cell a ray ends in is ever free, and from the
// first tracked frame on ~95 % of them are human.
TEST(SemanticGrid, SeenHumanCellsAreNeverFree) {
  Rig rig(/*two_cameras=*/true);
  rig.LoadBackground(rig.base);
  sim::Sequence seq;
  seq.Then(std::make_unique<sim::WalkWaypoints>(
               std::vector<Eigen::Vector2d>{{1.95, -0.7}, {1.6, 0.0}}, 1.0, false, M_PI),
           0.8)
      .Then(std::make_unique<sim::StandAndReach>(Eigen::Vector2d(1.6, 0.0), M_PI, 1.2, 0.6, true),
            1e9);
  int tracked_frames = 0;
  std::size_t free_total = 0;
  for (int f = 0; f < 20; ++f) {
    sim::Scene scene = rig.base;
    sim::AddHuman(&scene, seq.PoseAt(0.1 * f), 0, {40, 90, 200});
    const GridUpdate up = rig.Step(scene);
    const auto [seen, seen_free, seen_human] = SeenHumanCells(rig, scene);
    ASSERT_GT(seen, 100u);
    free_total += seen_free;
    if (up.people.empty()) continue;  // legs not paired yet in this rig (frames 0-6)
    ++tracked_frames;
    EXPECT_EQ(seen_free, 0u) << "frame " << f;
    // Measured: >= 0.947 every tracked frame (0.994 on average in the bench).
    EXPECT_GE(static_cast<double>(seen_human), 0.94 * static_cast<double>(seen)) << "frame " << f;
  }
  EXPECT_GE(tracked_frames, 10);
  // Known residual: one free seen cell in one untracked frame (measured), not more: a cell that
  // was occupied, partly hidden from one camera, cleared by the other (holding occupied cells
  // leaves trails behind a walking person, see WalkingPersonGetsHumanCellsWithStableId).
  EXPECT_LE(free_total, 1u);
}

// The cooking-island case (ilot-bench scenarios, seen_human_cells_free_max 1): a limb's surface
// cuts the corner of a cell, outside the inscribed footprint the cell's miss test reads, so every
// footprint ray passes the cell while a ray beside them ends in it. A thin limb sweeps over
// sub-cell offsets in front of both cameras: no cell a noise-free ray ends in is ever free.
TEST(SemanticGrid, ACellARayEndsInIsNeverFreeWhereverTheSurfaceCutsIt) {
  Rig rig(/*two_cameras=*/true);
  rig.LoadBackground(rig.base);
  for (int f = 0; f < 3; ++f) rig.Step(rig.base);  // the air around the limb is free
  std::size_t seen = 0, seen_free = 0;
  for (int f = 0; f < 40; ++f) {
    sim::Scene scene = rig.base;
    const double x = 1.2 + 0.0037 * f, y = -0.2 + 0.0061 * f;
    scene.AddCapsule({x, y, 0.25}, {x + 0.05, y - 0.02, 0.9}, 0.035, Label::kHuman, {40, 90, 200});
    rig.Step(scene);
    const auto by_label = SeenHumanLabels(rig, scene);
    for (std::size_t n : by_label) seen += n;
    seen_free += by_label[static_cast<std::size_t>(CellLabel::kFree)];
    EXPECT_EQ(by_label[static_cast<std::size_t>(CellLabel::kFree)], 0u) << "frame " << f;
  }
  EXPECT_GT(seen, 2000u);
  EXPECT_EQ(seen_free, 0u);
}

// A person walks up to a box that was there before and reaches into it: the box does not
// become human (it does when the growth bound is off, so the scene does exercise it).
TEST(SemanticGrid, CamerasKeepAPersonWhoseLegsAreHidden) {
  auto human_after_legs_hidden = [](int support_cells) {
    GridParams params;
    params.person_support_cells = support_cells;
    Rig rig(/*two_cameras=*/true, 2, params);
    rig.LoadBackground(rig.base);
    const sim::HumanPose pose{.position_W = {1.6, 0.0}, .heading_rad = M_PI};
    sim::Scene scene = rig.base;
    sim::AddHuman(&scene, pose, 0, {40, 90, 200});
    for (int f = 0; f < 5; ++f) rig.Step(scene);
    EXPECT_GT(rig.grid->Count(CellLabel::kHuman), 500u);
    std::size_t human = 0;
    for (int f = 0; f < 30; ++f) {  // 3 s, the LiDAR sees an empty cell: legs hidden
      const GridUpdate up = rig.Step(scene, 0.1, {}, &rig.base);
      human = rig.grid->Count(CellLabel::kHuman);
      if (up.people.empty()) break;
    }
    return human;
  };
  EXPECT_GT(human_after_legs_hidden(20), 500u) << "the cameras keep the track";
  EXPECT_EQ(human_after_legs_hidden(1 << 30), 0u) << "without support the track coasts out";
}

TEST(SemanticGrid, BackgroundTableLegsAreNoPersonEvenBelowTheGrid) {
  // A grid that starts 0.3 m above the floor (like the robot-centred Baxter grid), the LiDAR at
  // 0.21 m below it, and a background table whose two legs, 0.3 m apart, look like a person's.
  Rig rig(/*two_cameras=*/true);
  rig.spec.origin_0.z() = 0.3;
  rig.MakeGrid();
  rig.base.AddBox(At(1.5, 0.0, 0.72), {0.3, 0.4, 0.02}, Label::kBackground, {150, 100, 60});
  for (double y : {-0.15, 0.15}) {
    rig.base.AddCylinder(At(1.5, y, 0.35), 0.05, 0.35, Label::kBackground, {90, 90, 90});
  }
  rig.LoadBackground(rig.base);
  for (int f = 0; f < 10; ++f) {
    const GridUpdate up = rig.Step(rig.base);
    EXPECT_TRUE(up.people.empty()) << "frame " << f << ": a track at the table legs";
  }
  // A real person beside the table is still tracked.
  sim::Scene scene = rig.base;
  sim::AddHuman(&scene, {.position_W = {1.5, -0.7}, .heading_rad = M_PI}, 0, {40, 90, 200});
  GridUpdate up;
  for (int f = 0; f < 4; ++f) up = rig.Step(scene);
  ASSERT_EQ(up.people.size(), 1u);
  EXPECT_LT((up.people[0].position_W - Eigen::Vector2d(1.5, -0.7)).norm(), 0.15);
}

TEST(SemanticGrid, WithoutALidarWhatAppearsIsHumanForAWhile) {
  // Cameras only (the SCARA cell): a box there from the start stays an obstacle; a hand-sized
  // box that appears later is human for new_obstacles_human_s, then an obstacle.
  auto run = [](double window_s) {
    GridParams params;
    params.new_obstacles_human_s = window_s;
    Rig rig(/*two_cameras=*/true);
    rig.MakeGrid(params, /*lidar=*/false);
    rig.LoadBackground(rig.base);
    sim::Scene scene = rig.base;
    scene.AddBox(At(1.6, 0.5, 0.3), {0.1, 0.1, 0.3}, Label::kObstacle, {200, 40, 40});
    for (int f = 0; f < 15; ++f) rig.Step(scene);  // 1.5 s: past the warm-up
    scene.AddBox(At(1.6, -0.4, 0.5), {0.06, 0.06, 0.06}, Label::kObstacle, {200, 40, 40});
    std::vector<CellLabel> hand_label;  // per frame, the label of the new box's centre
    for (int f = 0; f < 60; ++f) {
      rig.Step(scene);
      hand_label.push_back(rig.At3(1.6, -0.4, 0.55));
    }
    return std::pair{hand_label, rig.At3(1.6, 0.5, 0.61)};
  };
  const auto [automatic, old_box] = run(-1.0);  // no LiDAR: on, 5 s
  EXPECT_EQ(old_box, CellLabel::kObstacle);
  EXPECT_EQ(automatic[3], CellLabel::kHuman);
  EXPECT_EQ(automatic[45], CellLabel::kHuman) << "4.6 s after it appeared";
  EXPECT_EQ(automatic[55], CellLabel::kObstacle) << "5.6 s after it appeared";
  const auto [off, unused] = run(0.0);
  EXPECT_EQ(off[3], CellLabel::kObstacle);
  const auto [short_window, unused2] = run(1.0);
  EXPECT_EQ(short_window[3], CellLabel::kHuman);
  EXPECT_EQ(short_window[20], CellLabel::kObstacle);
}

TEST(SemanticGrid, RegionGrowingDoesNotSpillIntoPriorObstacle) {
  auto run = [](bool bounded) {
    GridParams params;
    params.grow_only_into_new_obstacles = bounded;
    Rig rig(/*two_cameras=*/true);
    rig.MakeGrid(params);
    rig.LoadBackground(rig.base);
    sim::Scene with_box = rig.base;
    with_box.AddBox(At(1.6, 0.55, 0.6), {0.3, 0.1, 0.6}, Label::kObstacle, {200, 40, 40});
    for (int f = 0; f < 3; ++f) rig.Step(with_box);  // the box alone
    sim::Sequence seq;
    seq.Then(std::make_unique<sim::WalkWaypoints>(
                 std::vector<Eigen::Vector2d>{{1.95, -0.6}, {1.6, 0.0}}, 1.0, false, M_PI),
             0.8)
        .Then(std::make_unique<sim::StandAndReach>(Eigen::Vector2d(1.6, 0.0), M_PI / 2, 1.0, 0.8,
                                                   true),
              1e9);
    std::size_t spilled = 0, human = 0;
    for (int f = 0; f < 20; ++f) {
      sim::Scene scene = with_box;
      sim::AddHuman(&scene, seq.PoseAt(0.1 * f), 0, {40, 90, 200});
      rig.Step(scene);
      for (std::uint32_t c = 0; c < rig.spec.Cells(); ++c) {
        if (rig.grid->label(c) != CellLabel::kHuman) continue;
        ++human;
        const Eigen::Vector3d p = rig.spec.Center(c);
        spilled += scene.FindContaining(p, Label::kHuman, 0.075) < 0 &&
                   scene.FindContaining(p, Label::kObstacle, 0.03) >= 0;
      }
    }
    return std::pair{spilled, human};
  };
  const auto [spilled_bounded, human_bounded] = run(true);
  const auto [spilled_free, human_free] = run(false);
  EXPECT_GT(spilled_free, 200u);  // the unbounded growth does absorb the box
  EXPECT_LE(spilled_bounded, spilled_free / 20);
  EXPECT_GT(human_bounded, 5000u);
}

TEST(PeopleTracker, CameraSupportKeepsATrackWhoseLegsAreHidden) {
  TrackerParams params;
  params.max_coast_frames = 4;
  PeopleTracker dut(params);
  for (int f = 0; f < 3; ++f) dut.Update(0.1 * f, {{Eigen::Vector2d(1.0, 0.0), true}});
  ASSERT_EQ(dut.people().size(), 1u);
  const int id = dut.people()[0].id;
  dut.Support(id + 100, Eigen::Vector2d(5.0, 5.0));  // unknown id: ignored
  for (int f = 3; f < 20; ++f) {  // legs hidden for 17 frames, the body seen 0.2 m away
    dut.Update(0.1 * f, {});
    ASSERT_EQ(dut.people().size(), 1u) << "frame " << f;
    EXPECT_EQ(dut.people()[0].id, id);
    dut.Support(id, Eigen::Vector2d(1.2, 0.0));
  }
  EXPECT_NEAR(dut.people()[0].position_W.x(), 1.2, 0.05);
  for (int f = 20; f < 26; ++f) dut.Update(0.1 * f, {});  // nothing sees it any more
  EXPECT_TRUE(dut.people().empty());
}

TEST(PeopleTracker, CoastsWhenLegsHiddenThenDrops) {
  TrackerParams params;
  params.max_coast_frames = 4;
  PeopleTracker dut(params);
  for (int f = 0; f < 5; ++f) dut.Update(0.1 * f, {{Eigen::Vector2d(1.0 + 0.1 * f, 0.0), true}});
  ASSERT_EQ(dut.people().size(), 1u);
  const int id = dut.people()[0].id;
  EXPECT_NEAR(dut.people()[0].velocity_W_mps.x(), 1.0, 0.25);
  for (int f = 5; f < 9; ++f) {
    dut.Update(0.1 * f, {});
    ASSERT_EQ(dut.people().size(), 1u);
    EXPECT_EQ(dut.people()[0].id, id);
    EXPECT_EQ(dut.people()[0].missed_frames, f - 4);
  }
  // Re-acquired near the coasted prediction: same id.
  dut.Update(0.9, {{Eigen::Vector2d(1.75, 0.0), true}});
  ASSERT_EQ(dut.people().size(), 1u);
  EXPECT_EQ(dut.people()[0].id, id);
  for (int f = 10; f < 16; ++f) dut.Update(0.1 * f, {});
  EXPECT_TRUE(dut.people().empty());
  // A lone detection never creates a published track.
  dut.Update(2.0, {{Eigen::Vector2d(0.0, 0.0), true}});
  EXPECT_TRUE(dut.people().empty());
}

TEST(LegDetector, FindsBothLegsOfASimulatedPerson) {
  sim::Scene scene;
  sim::HumanPose pose;
  pose.position_W = {2.0, 0.5};
  pose.heading_rad = 3.0;
  sim::AddHuman(&scene, pose, 0, {});
  scene.AddCylinder(At(1.0, -1.0, 0.5), 0.4, 0.5, Label::kObstacle, {});  // too wide
  sim::LidarConfig lc{.X_WL = At(0.0, 0.0, 0.21), .noise_stddev_m = 0.005};
  sim::Lidar lidar(lc);
  const sim::LidarScan scan = lidar.Render(scene);
  LegDetector dut;
  const auto dets = dut.Detect(
      {lc.X_WL, lc.angle_min_rad, lc.angle_increment_rad, lc.num_beams(), lc.max_range_m},
      scan.ranges_m);
  ASSERT_EQ(dut.last_legs().size(), 2u);
  ASSERT_EQ(dets.size(), 1u);
  EXPECT_TRUE(dets[0].paired);
  EXPECT_LT((dets[0].position_W - pose.position_W).norm(), 0.05);
}

TEST(SemanticGrid, RejectsMalformedFramesWithoutTouchingTheGrid) {
  Rig rig;
  std::vector<float> bad(10, 1.0f);
  FrameInput in;
  in.stamp_ns = 5;
  in.depth.push_back({0, bad, nullptr});
  EXPECT_EQ(rig.grid->Update(in).status().code(), absl::StatusCode::kInvalidArgument);
  in.depth.clear();
  in.depth.push_back({3, bad, nullptr});
  EXPECT_EQ(rig.grid->Update(in).status().code(), absl::StatusCode::kInvalidArgument);
  in.depth.clear();
  const std::vector<float> good(static_cast<std::size_t>(320) * 240, 2.0f);
  in.depth.push_back({0, good, nullptr});
  in.depth.push_back({0, good, nullptr});
  const auto twice = rig.grid->Update(in);
  EXPECT_EQ(twice.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(twice.status().message().find("twice"), std::string::npos) << twice.status();
  in.depth.clear();
  in.robot_W.push_back({{NAN, 0, 0}, {0, 0, 0}, 0.1});
  EXPECT_EQ(rig.grid->Update(in).status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(rig.grid->Count(CellLabel::kUnknown), rig.spec.Cells());
  in.robot_W.clear();
  ASSERT_TRUE(rig.grid->Update(in).ok());
  in.stamp_ns = 4;
  EXPECT_EQ(rig.grid->Update(in).status().code(), absl::StatusCode::kInvalidArgument);
}

TEST(GridExport, WritesColorOcTreeAndPngs) {
  Rig rig;
  sim::Scene scene = rig.base;
  rig.LoadBackground(scene);
  scene.AddBox(At(1.0, 0.3, 0.15), {0.15, 0.15, 0.15}, Label::kObstacle, {200, 40, 40});
  rig.Step(scene);
  const std::string dir = ::testing::TempDir();
  const std::string ot = dir + "/perception_test_grid.ot";
  ASSERT_TRUE(WriteColorOcTree(*rig.grid, ot).ok());
  EXPECT_GT(std::filesystem::file_size(ot), 1000u);
  const cv::Mat top = RenderTopView(*rig.grid, 3);
  EXPECT_EQ(top.cols, 81 * 3);
  // The box's top is red-ish in the top view (x = 1.0, y = 0.3).
  const int col = static_cast<int>((1.0 - rig.spec.origin_0.x()) / 0.025) * 3 + 1;
  const int row = (80 - static_cast<int>((0.3 - rig.spec.origin_0.y()) / 0.025)) * 3 + 1;
  const cv::Vec3b px = top.at<cv::Vec3b>(row, col);
  EXPECT_GT(px[2], 2 * px[0]);
  ASSERT_TRUE(WritePng(top, dir + "/perception_test_top.png").ok());
  ASSERT_TRUE(WritePng(RenderSlices(*rig.grid, {2, 8, 20}), dir + "/perception_test_z.png").ok());
  EXPECT_EQ(cv::imread(dir + "/perception_test_top.png").cols, 81 * 3);
}

}  // namespace
}  // namespace ilot::perception
