#include <gtest/gtest.h>

#include <cmath>

#include "ilot/sim/human.h"
#include "ilot/sim/scene.h"
#include "ilot/sim/sensors.h"

namespace ilot::sim {
namespace {

PinholeIntrinsics SmallK() { return {200.0, 200.0, 80.0, 60.0, 160, 120}; }

Eigen::Isometry3d Translation(double x, double y, double z) {
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.translation() = Eigen::Vector3d(x, y, z);
  return X;
}

TEST(DepthCamera, PlaneDepthIsConstantZ) {
  Scene scene;
  scene.AddBox(Translation(0, 0, 2.1), {5, 5, 0.1}, Label::kBackground, {});
  DepthCamera dut({.K = SmallK(), .X_WC = Eigen::Isometry3d::Identity(), .noise_stddev_m = 0});
  const DepthImage img = dut.Render(scene);
  ASSERT_EQ(img.width, 160);
  EXPECT_NEAR(img.at(80, 60), 2.0f, 1e-4);
  EXPECT_NEAR(img.at(0, 0), 2.0f, 1e-4);
  EXPECT_NEAR(img.at(159, 119), 2.0f, 1e-4);
}

TEST(DepthCamera, SphereDepthMatchesAnalyticRoot) {
  Scene scene;
  scene.AddSphere({0.2, -0.1, 3.0}, 0.5, Label::kObstacle, {});
  DepthCamera dut({.K = SmallK(), .noise_stddev_m = 0});
  const DepthImage img = dut.Render(scene);
  const PinholeIntrinsics K = SmallK();
  int hits = 0;
  for (int v = 0; v < K.height; v += 3) {
    for (int u = 0; u < K.width; u += 3) {
      const Eigen::Vector3d d((u - K.cu) / K.fx, (v - K.cv) / K.fy, 1.0);
      const Eigen::Vector3d c(0.2, -0.1, 3.0);
      const double a = d.dot(d), b = d.dot(c), cc = c.dot(c) - 0.25;
      const double disc = b * b - a * cc;
      if (disc < 0) {
        EXPECT_EQ(img.at(u, v), 0.0f) << u << "," << v;
      } else {
        ++hits;
        EXPECT_NEAR(img.at(u, v), (b - std::sqrt(disc)) / a, 1e-3) << u << "," << v;
      }
    }
  }
  EXPECT_GT(hits, 50);
}

// The culled renderer must agree with brute-force double-precision ray casting.
TEST(DepthCamera, CulledRenderMatchesBruteForceOnRandomScene) {
  Scene scene;
  NoiseStream rng(7);
  auto r = [&](double lo, double hi) {
    return lo + (hi - lo) * static_cast<double>(rng.Uniform());
  };
  scene.AddBox(Translation(0, 0, 6.0), {10, 10, 0.1}, Label::kBackground, {});
  for (int i = 0; i < 30; ++i) {
    const Eigen::Vector3d c(r(-1.5, 1.5), r(-1, 1), r(1.0, 5.0));
    Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
    X.linear() = Eigen::AngleAxisd(r(0, 3), Eigen::Vector3d(r(-1, 1), r(-1, 1), 1).normalized())
                     .toRotationMatrix();
    X.translation() = c;
    switch (i % 4) {
      case 0:
        scene.AddBox(X, {r(0.05, 0.4), r(0.05, 0.4), r(0.05, 0.4)}, Label::kObstacle, {});
        break;
      case 1:
        scene.AddCylinder(X, r(0.05, 0.3), r(0.1, 0.5), Label::kObstacle, {});
        break;
      case 2:
        scene.AddSphere(c, r(0.05, 0.4), Label::kObstacle, {});
        break;
      default:
        scene.AddCapsule(c, c + Eigen::Vector3d(r(-.5, .5), r(-.5, .5), r(-.5, .5)), r(0.03, 0.2),
                         Label::kHuman, {});
        break;
    }
  }
  Eigen::Isometry3d X_WC = Eigen::Isometry3d::Identity();
  X_WC.linear() = Eigen::AngleAxisd(0.1, Eigen::Vector3d::UnitY()).toRotationMatrix();
  DepthCamera dut({.K = SmallK(), .X_WC = X_WC, .max_range_m = 20, .noise_stddev_m = 0});
  DepthImage img;
  std::vector<int> prim;
  dut.RenderTruth(scene, &img, &prim);
  const PinholeIntrinsics K = SmallK();
  int mismatches = 0;
  for (int v = 0; v < K.height; ++v) {
    for (int u = 0; u < K.width; ++u) {
      const Eigen::Vector3d d_C((u - K.cu) / K.fx, (v - K.cv) / K.fy, 1.0);
      const auto hit = scene.Raycast(X_WC.translation(), X_WC.linear() * d_C.normalized(), 20.0);
      const double z = hit ? hit->t_m / d_C.norm() : 0.0;
      if (std::abs(z - static_cast<double>(img.at(u, v))) > 2e-3) ++mismatches;
    }
  }
  EXPECT_LE(mismatches, 3);  // float vs double at grazing silhouettes only
}

TEST(DepthCamera, DeterministicUnderSeedAndNoiseHasRequestedStatistics) {
  Scene scene;
  scene.AddBox(Translation(0, 0, 2.1), {5, 5, 0.1}, Label::kBackground, {});
  DepthCameraConfig cfg{
      .K = SmallK(), .noise_stddev_m = 0.01, .dropout_probability = 0.05, .seed = 42};
  DepthCamera a(cfg), b(cfg);
  cfg.seed = 43;
  DepthCamera c(cfg);
  const DepthImage ia = a.Render(scene), ib = b.Render(scene), ic = c.Render(scene);
  EXPECT_EQ(ia.depth_m, ib.depth_m);
  EXPECT_NE(ia.depth_m, ic.depth_m);
  EXPECT_NE(a.Render(scene).depth_m, ia.depth_m);  // the stream advances per frame
  double sum = 0, sum2 = 0;
  int valid = 0, dropped = 0;
  for (float z : ia.depth_m) {
    if (z == 0.0f) {
      ++dropped;
      continue;
    }
    ++valid;
    const double e = static_cast<double>(z) - 2.0;
    sum += e;
    sum2 += e * e;
  }
  const double n = static_cast<double>(ia.depth_m.size());
  EXPECT_NEAR(dropped / n, 0.05, 0.01);
  EXPECT_NEAR(sum / valid, 0.0, 1e-3);
  EXPECT_NEAR(std::sqrt(sum2 / valid), 0.01, 1e-3);
}

// A camera renders a scene's static primitives once (Scene::MarkStatic) and then only the moving
// ones: every frame must equal a full render of the same scene, also after the static part
// changes (a new MarkStatic) and for a copy of the camera.
TEST(DepthCamera, StaticCacheRendersExactlyWhatAFullRenderDoes) {
  NoiseStream rng(11);
  auto r = [&](double lo, double hi) {
    return lo + (hi - lo) * static_cast<double>(rng.Uniform());
  };
  auto background = [&](int n) {
    Scene scene;
    scene.AddBox(Translation(0, 0, 6), {8, 8, 0.1}, Label::kBackground, {});
    for (int i = 0; i < n; ++i) {
      scene.AddBox(Translation(r(-2, 2), r(-1.5, 1.5), r(2, 5)), {r(.1, .8), r(.1, .8), r(.1, .5)},
                   Label::kObstacle, {});
    }
    scene.MarkStatic();
    return scene;
  };
  Eigen::Isometry3d X_WC = Eigen::Isometry3d::Identity();
  X_WC.linear() = Eigen::AngleAxisd(0.15, Eigen::Vector3d::UnitX()).toRotationMatrix();
  const DepthCameraConfig config{.K = SmallK(),
                                 .X_WC = X_WC,
                                 .max_range_m = 20,
                                 .noise_stddev_m = 0.01,
                                 .dropout_probability = 0.02,
                                 .seed = 5};
  DepthCamera cached(config), full(config);
  RgbCamera rgb_cached({.K = SmallK(), .X_WC = X_WC, .max_range_m = 20});
  RgbCamera rgb_full = rgb_cached;
  Scene statics = background(6);
  for (int frame = 0; frame < 8; ++frame) {
    if (frame == 4) statics = background(3);  // the static part changes: the cache must follow
    Scene scene = statics;
    ASSERT_EQ(scene.static_id(), statics.static_id());
    for (int i = 0; i < 5; ++i) {  // moving people in front of and between the boxes
      const Eigen::Vector3d a(r(-1.5, 1.5), r(-1, 1), r(1, 5));
      scene.AddCapsule(a, a + Eigen::Vector3d(r(-.4, .4), r(-.4, .4), r(-.4, .4)), r(.05, .2),
                       Label::kHuman, {});
    }
    Scene unmarked;  // the same primitives with nothing static: rendered in full
    for (const Primitive& p : scene.primitives()) unmarked.Add(p);
    ASSERT_EQ(unmarked.static_id(), 0u);
    const DepthImage a = cached.Render(scene), b = full.Render(unmarked);
    ASSERT_EQ(a.depth_m, b.depth_m) << "frame " << frame;
    const cv::Mat ca = rgb_cached.Render(scene), cb = rgb_full.Render(unmarked);
    EXPECT_EQ(cv::norm(ca, cb, cv::NORM_INF), 0.0) << "frame " << frame;
  }
  // Truncating into the static primitives unmarks them.
  Scene cut = statics;
  cut.Truncate(1);
  EXPECT_EQ(cut.static_id(), 0u);
  EXPECT_EQ(cut.static_count(), 0u);
}

TEST(RgbCamera, ColourOfHitPrimitiveShaded) {
  Scene scene;
  scene.AddBox(Translation(0, 0, 2.1), {5, 5, 0.1}, Label::kBackground, {200, 100, 50});
  RgbCamera dut({.K = SmallK()});
  const cv::Mat img = dut.Render(scene);
  const cv::Vec3b centre = img.at<cv::Vec3b>(60, 80);  // facing the plane: full shade
  EXPECT_NEAR(centre[2], 200, 2);
  EXPECT_NEAR(centre[1], 100, 2);
  EXPECT_NEAR(centre[0], 50, 2);
  EXPECT_LT(img.at<cv::Vec3b>(0, 0)[2], centre[2]);  // oblique: darker
}

TEST(Lidar, RangeToCylinderAndToHumanLegs) {
  Scene scene;
  scene.AddCylinder(Translation(2.0, 0.0, 0.5), 0.07, 0.5, Label::kObstacle, {});
  Lidar dut({.X_WL = Translation(0, 0, 0.2), .noise_stddev_m = 0});
  const LidarScan scan = dut.Render(scene);
  const int centre = static_cast<int>(std::lround(-scan.angle_min_rad / scan.angle_increment_rad));
  EXPECT_NEAR(scan.ranges_m[centre], 1.93f, 1e-4);
  EXPECT_EQ(scan.ranges_m[centre + 100], 0.0f);

  Scene person;
  HumanPose pose;
  pose.position_W = {2.0, 0.0};
  pose.heading_rad = 3.14159;
  AddHuman(&person, pose, 0, {});
  const LidarScan legs = dut.Render(person);
  for (double y : {0.1, -0.1}) {
    const double a = std::atan2(y, 2.0);
    const int i =
        static_cast<int>(std::lround((a - legs.angle_min_rad) / legs.angle_increment_rad));
    EXPECT_NEAR(legs.ranges_m[i], std::hypot(2.0, y) - 0.07, 3e-3);
  }
  EXPECT_EQ(legs.ranges_m[centre], 0.0f);  // between the legs
}

TEST(Human, BehavioursAreDeterministicAndStayInZone) {
  WalkWaypoints walk({{3.0, 0.0}, {1.0, 0.0}}, 1.0, false, 3.14159);
  EXPECT_NEAR(walk.PoseAt(1.0).position_W.x(), 2.0, 1e-9);
  EXPECT_NEAR(walk.PoseAt(10.0).position_W.x(), 1.0, 1e-9);
  EXPECT_NEAR(walk.PoseAt(10.0).heading_rad, 3.14159, 1e-9);

  StandAndReach reach({1.0, 0.0}, 0.0, 4.0, 2.0);
  EXPECT_NEAR(reach.PoseAt(1.0).right_arm_reach, 1.0, 1e-9);
  EXPECT_NEAR(reach.PoseAt(3.0).right_arm_reach, 0.0, 1e-9);
  const auto body = HumanBody(reach.PoseAt(1.0));
  ASSERT_EQ(body.size(), 6u);
  EXPECT_NEAR(body[4].b_W.z(), BodyDims{}.shoulder_height_m, 1e-9);  // arm horizontal
  EXPECT_GT(body[4].b_W.x(), 1.5);

  const std::vector<Eigen::Vector2d> zone{{0, 0}, {2, 0}, {2, 1}, {1, 1}, {1, 2}, {0, 2}};
  RandomWander w1(zone, 1.0, 5), w2(zone, 1.0, 5), w3(zone, 1.0, 6);
  EXPECT_EQ(w1.targets(), w2.targets());
  EXPECT_NE(w1.targets(), w3.targets());
  for (double t = 0; t < 60; t += 0.1) {
    EXPECT_TRUE(InsidePolygon(zone, w1.PoseAt(t).position_W)) << t;
  }

  Sequence seq;
  seq.Then(std::make_unique<WalkWaypoints>(walk), 3.0)
      .Then(std::make_unique<StandAndReach>(reach), 100.0);
  EXPECT_NEAR(seq.PoseAt(1.0).position_W.x(), 2.0, 1e-9);
  EXPECT_NEAR(seq.PoseAt(4.0).right_arm_reach, 1.0, 1e-9);
}

}  // namespace
}  // namespace ilot::sim
