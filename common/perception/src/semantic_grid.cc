#include "ilot/perception/semantic_grid.h"

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <limits>

#include "absl/strings/str_cat.h"
#include "ilot/perception/cell_update.h"
#include "ilot/util/parallel.h"

namespace ilot::perception {
namespace {

using cell::kHit;
using cell::kLidarMiss;
using cell::kMiss;
using cell::kPartial;
using cell::kPrior;
using cell::kStrongHit;
using cell::kWeakMiss;
constexpr std::uint8_t kBackgroundFlag = 1, kRobotFlag = 2, kPriorObstacleFlag = 4;
// A robot cell some person's cells may claim this frame (ClaimForPeople): only these are scanned
// for the rays that end in them, the others' label and claim do not depend on it.
constexpr std::uint8_t kClaimableFlag = 8;

constexpr float kInf = std::numeric_limits<float>::infinity();
// Cell shards of the camera pass (bands of grid rows), claimed by ParallelFor's threads.
constexpr int kShards = 32;
// Half the cell's diagonal over its edge: the circumscribed radius of a cell is kRim * a.
constexpr double kRim = 0.8660254037844386;

// Half-width in pixels of the box that holds the image of a cell (circumscribed sphere of radius
// rc at depth z, its nearest part at z - h) around its centre pixel; the same arithmetic in
// AddCamera (the window) and ResolvePartial (the exact scan).
int RimHalfWidth(float f_px, float rc_m, float z_m, float h_m) {
  return static_cast<int>(std::ceil(f_px * rc_m / std::max(z_m - h_m, 0.5f * z_m)));
}

std::uint8_t L(CellLabel l) { return static_cast<std::uint8_t>(l); }

bool Finite(const Eigen::Vector3d& v) { return v.allFinite(); }

}  // namespace

const char* ToString(CellLabel label) {
  switch (label) {
    case CellLabel::kUnknown:
      return "unknown";
    case CellLabel::kFree:
      return "free";
    case CellLabel::kRobot:
      return "robot";
    case CellLabel::kBackground:
      return "background";
    case CellLabel::kHuman:
      return "human";
    case CellLabel::kObstacle:
      return "obstacle";
  }
  return "?";
}

struct SemanticGrid::CameraState {
  struct Entry {
    std::uint32_t cell;
    std::uint32_t window;  // offset into the pyramid's window array: the inscribed footprint
    std::uint32_t rim;     // the same for the box holding the whole image of the cell
    std::uint32_t pixel;   // centre pixel (for colour)
    float z_m;
  };
  CameraState(const PinholeCamera& m) : model(m), pyramid(m.width, m.height) {}
  PinholeCamera model;
  MinMaxPyramid pyramid;
  std::uint32_t used_levels = 0;
  float footprint_r_m = 0.0f;
  float rim_r_m = 0.0f;  // circumscribed radius of a cell
  // Partly hidden cells of this frame, resolved once every sensor is fused.
  struct Pending {
    std::uint32_t cell;
    std::uint32_t pixel;
    float z_m;
    // 0: partly hidden (scan the inscribed footprint). Else the footprint's rays pass the cell
    // but a ray of its rim may end in it: scan the rim, and when none does these bits (kMiss or
    // kWeakMiss: the footprint's outcome).
    std::uint8_t rim_fallback;
  };
  // The camera's cells split into shards of disjoint cells (bands of grid rows j), fused in
  // parallel; each shard's entries are sorted by pixel so the depth image is read in order.
  struct Shard {
    std::vector<Entry> entries;
    std::vector<Pending> pending;  // sized once: at most one per entry
    std::size_t n_pending = 0;
  };
  std::vector<Shard> shards;
  // Per pixel: the nearest near face (z - h) of the fixed robot's cells (SetFixedRobot: its
  // torso, head, pedestal) whose image covers it, +inf where none; empty when the grid has none.
  // Built at the first update (PrepareStaticOcclusion).
  std::vector<float> static_near;
  const float* depth = nullptr;
  const cv::Mat* bgr = nullptr;
};

SemanticGrid::SemanticGrid(grid::WorkspaceGrid spec, GridParams params)
    : spec_(spec),
      params_(params),
      occ_(spec.Cells(), kPrior),
      know_(spec.Cells(), 0.0f),
      labels_(spec.Cells(), L(CellLabel::kUnknown)),
      next_labels_(spec.Cells(), L(CellLabel::kUnknown)),
      obs_(spec.Cells(), 0),
      flags_(spec.Cells(), 0),
      hit_z_(spec.Cells(), kInf),
      colour_(spec.Cells()),
      visit_stamp_(spec.Cells(), 0),
      detector_(params.legs),
      tracker_(params.tracker) {}

SemanticGrid::~SemanticGrid() = default;

int SemanticGrid::AddCamera(const PinholeCamera& camera) {
  auto cam = std::make_unique<CameraState>(camera);
  const Eigen::Isometry3d X_CW = camera.X_WC.inverse();
  const double a = spec_.cell_m;
  const double r = static_cast<double>(params_.footprint_radius_factor) * a;
  const double h = static_cast<double>(params_.hit_half_depth_factor) * a;
  cam->shards.resize(kShards);
  const std::size_t n = spec_.Cells();
  for (std::uint32_t c = 0; c < n; ++c) {
    const Eigen::Vector3d p_C = X_CW * spec_.Center(c);
    const double z = p_C.z();
    if (z < static_cast<double>(params_.min_depth_m) || p_C.norm() > camera.max_range_m + h)
      continue;
    const double u = camera.fx * p_C.x() / z + camera.cu + 0.5;
    const double v = camera.fy * p_C.y() / z + camera.cv + 0.5;
    if (u < 0 || v < 0 || u >= camera.width || v >= camera.height) continue;
    const double du = camera.fx * r / z, dv = camera.fy * r / z;
    auto clampi = [](double x, int hi) {
      return std::clamp(static_cast<int>(std::floor(x)), 0, hi - 1);
    };
    const int u_lo = clampi(u - du, camera.width), u_hi = clampi(u + du, camera.width);
    const int v_lo = clampi(v - dv, camera.height), v_hi = clampi(v + dv, camera.height);
    const MinMaxPyramid::WindowRef w = cam->pyramid.WindowFor(u_lo, u_hi, v_lo, v_hi);
    cam->used_levels |= 1u << w.level;
    // The rim: the box around the centre pixel that holds the image of the whole cell.
    const int pu = static_cast<int>(std::floor(u)), pv = static_cast<int>(std::floor(v));
    const float zf = static_cast<float>(z), hf = static_cast<float>(h);
    const int ru =
        RimHalfWidth(static_cast<float>(camera.fx), static_cast<float>(kRim * a), zf, hf);
    const int rv =
        RimHalfWidth(static_cast<float>(camera.fy), static_cast<float>(kRim * a), zf, hf);
    const MinMaxPyramid::WindowRef wr =
        cam->pyramid.WindowFor(std::max(0, pu - ru), std::min(camera.width - 1, pu + ru),
                               std::max(0, pv - rv), std::min(camera.height - 1, pv + rv));
    cam->used_levels |= 1u << wr.level;
    const int shard = spec_.Unflat(c)[1] * kShards / spec_.dims[1];
    cam->shards[static_cast<std::size_t>(shard)].entries.push_back(
        {c, static_cast<std::uint32_t>(cam->pyramid.Offset(w)),
         static_cast<std::uint32_t>(cam->pyramid.Offset(wr)),
         static_cast<std::uint32_t>(pv * camera.width + pu), zf});
  }
  cam->footprint_r_m = static_cast<float>(r);
  cam->rim_r_m = static_cast<float>(kRim * a);
  // Pixel order: depth and pyramid reads stream through memory, the per-cell bit writes go to
  // a byte array that stays in cache.
  for (CameraState::Shard& sh : cam->shards) {
    sh.pending.resize(sh.entries.size());
    std::stable_sort(
        sh.entries.begin(), sh.entries.end(),
        [](const CameraState::Entry& x, const CameraState::Entry& y) { return x.pixel < y.pixel; });
  }
  cameras_.push_back(std::move(cam));
  return static_cast<int>(cameras_.size()) - 1;
}

int SemanticGrid::AddLidar(const PlanarLidar& lidar) {
  lidars_.push_back(lidar);
  return static_cast<int>(lidars_.size()) - 1;
}

absl::Status SemanticGrid::SetBackground(const std::vector<std::uint32_t>& cells,
                                         const std::vector<std::uint32_t>& margin) {
  if (background_set_ || updated_) {
    return absl::FailedPreconditionError("background is set once, before the first update");
  }
  for (std::uint32_t c : cells) {
    if (c >= spec_.Cells()) {
      return absl::InvalidArgumentError(absl::StrCat("background cell ", c, " out of range"));
    }
  }
  std::vector<std::uint8_t> is_bg(spec_.Cells(), 0);
  for (std::uint32_t c : cells) is_bg[c] = 1;
  for (std::uint32_t c : margin) {
    if (c >= spec_.Cells() || !is_bg[c]) {
      return absl::InvalidArgumentError(
          absl::StrCat("background margin cell ", c, " is not a background cell"));
    }
  }
  background_margin_ = margin;
  for (std::uint32_t c : cells) {
    flags_[c] |= kBackgroundFlag;
    labels_[c] = L(CellLabel::kBackground);
    know_[c] = 1.0f;
    occ_[c] = 1.0f;
  }
  background_set_ = true;
  return absl::OkStatus();
}

int SemanticGrid::person_of(std::uint32_t cell) const {
  auto it = std::lower_bound(human_owner_.begin(), human_owner_.end(),
                             std::pair<std::uint32_t, int>{cell, std::numeric_limits<int>::min()});
  return (it != human_owner_.end() && it->first == cell) ? it->second : -1;
}

std::vector<CellLabel> SemanticGrid::Labels() const {
  std::vector<CellLabel> out(labels_.size());
  std::memcpy(out.data(), labels_.data(), labels_.size());
  return out;
}

std::size_t SemanticGrid::Count(CellLabel label) const {
  return static_cast<std::size_t>(std::count(labels_.begin(), labels_.end(), L(label)));
}

void SemanticGrid::PrepareCamera(CameraState& cam, const DepthFrame& frame) {
  cam.pyramid.Build(frame.depth_m.data(), cam.used_levels);
  cam.depth = frame.depth_m.data();
  cam.bgr = frame.bgr;
}

void SemanticGrid::FuseCamera(CameraState& cam, std::size_t shard) {
  CameraState::Shard& sh = cam.shards[shard];
  const MinMax* win = cam.pyramid.windows();
  const float* depth = cam.depth;
  const float h = params_.hit_half_depth_factor * static_cast<float>(spec_.cell_m);
  const float miss_beyond = h + params_.free_margin_m;
  const cv::Mat* bgr = cam.bgr;
  std::uint8_t* obs = obs_.data();
  sh.n_pending = 0;
  for (const CameraState::Entry& e : sh.entries) {
    const MinMax mm = win[e.window];
    if (mm.min_m == kInf) continue;  // no return anywhere in the footprint
    const float z = e.z_m;
    const float lo = z - h, hi = z + h;
    const float c = depth[e.pixel];
    // The central ray ends in the cell, or the nearest / farthest surface of the footprint
    // lies in it.
    const bool centre_hit = c >= lo && c <= hi;
    bool hit = centre_hit || (mm.min_m >= lo && mm.min_m <= hi);
    if (!hit) {
      if (mm.min_m > hi) {
        // Every ray of the footprint passes the cell: clearly (strong miss) or only the
        // central one clearly (weak: never clears an occupied cell).
        const std::uint8_t pass = mm.min_m > z + miss_beyond ? kMiss
                                  : c > z + miss_beyond      ? kWeakMiss
                                                             : 0;
        if (pass == 0) continue;
        // A ray outside the inscribed footprint may still end in a corner of the cell (a limb
        // cutting it): a miss only when the rim's rays pass it too, else ResolvePartial scans.
        if (win[e.rim].min_m <= hi) {
          sh.pending[sh.n_pending++] = {e.cell, e.pixel, z, pass};
        } else {
          obs[e.cell] |= pass;
        }
        continue;
      }
      if (mm.max_m < lo) continue;  // hidden behind nearer surfaces
      // Partly hidden by something nearer, some rays reach or pass it: ResolvePartial.
      sh.pending[sh.n_pending++] = {e.cell, e.pixel, z, 0};
      continue;
    }
    if (bgr != nullptr && (!(obs[e.cell] & kHit) || z < hit_z_[e.cell])) {
      const cv::Vec3b px = bgr->at<cv::Vec3b>(static_cast<int>(e.pixel));
      colour_[e.cell] = {px[2], px[1], px[0]};
      hit_z_[e.cell] = z;
    }
    obs[e.cell] |= centre_hit ? (kHit | kStrongHit) : kHit;
  }
}

void SemanticGrid::PrepareStaticOcclusion() {
  std::vector<std::uint8_t> is_static(spec_.Cells(), 0);
  bool any = false;
  for (std::size_t c = 0; c < is_static.size(); ++c) {
    is_static[c] = !fixed_robot_.empty() && fixed_robot_[c];
    any |= is_static[c] != 0;
  }
  if (!any) return;
  const float h = params_.hit_half_depth_factor * static_cast<float>(spec_.cell_m);
  for (auto& cam : cameras_) {
    const int width = cam->model.width, height = cam->model.height;
    cam->static_near.assign(static_cast<std::size_t>(width) * height, kInf);
    const float fx = static_cast<float>(cam->model.fx), fy = static_cast<float>(cam->model.fy);
    for (const CameraState::Shard& sh : cam->shards) {
      for (const CameraState::Entry& e : sh.entries) {
        if (!is_static[e.cell]) continue;
        const int u = static_cast<int>(e.pixel % static_cast<std::uint32_t>(width));
        const int v = static_cast<int>(e.pixel / static_cast<std::uint32_t>(width));
        const int du = RimHalfWidth(fx, cam->rim_r_m, e.z_m, h);
        const int dv = RimHalfWidth(fy, cam->rim_r_m, e.z_m, h);
        const float near = e.z_m - h;
        for (int y = std::max(0, v - dv); y <= std::min(height - 1, v + dv); ++y) {
          float* row = cam->static_near.data() + static_cast<std::size_t>(y) * width;
          for (int x = std::max(0, u - du); x <= std::min(width - 1, u + du); ++x)
            row[x] = std::min(row[x], near);
        }
      }
    }
  }
}

int SemanticGrid::OccludedByStaticOrRobot(const CameraState& cam, int u0, int u1, int v0, int v1,
                                          float lo) const {
  // A return nearer than the fixed robot there (by more than depth noise) must lie on the moving
  // arm's surface; anything else is a person, a part, an obstacle (a hand over the arm too: it
  // is inside the arm's inflated volume, not on its surface). The background is no such
  // occluder: a person's feet on the floor lie within noise of it.
  const float tol = params_.free_margin_m;
  const int width = cam.model.width;
  const bool have_static = !cam.static_near.empty();
  bool any = false;  // some return is nearer (else the coarse window's occluder is elsewhere)
  const Eigen::Matrix3d& R = cam.model.X_WC.linear();
  const Eigen::Vector3d& t = cam.model.X_WC.translation();
  for (int y = v0; y <= v1; ++y) {
    const float* d = cam.depth + static_cast<std::size_t>(y) * width;
    const float* sn =
        have_static ? cam.static_near.data() + static_cast<std::size_t>(y) * width : nullptr;
    for (int x = u0; x <= u1; ++x) {
      const float z = d[x];
      if (!(z > 0.0f && z < lo)) continue;
      any = true;
      if (sn != nullptr && z >= sn[x] - tol) continue;
      const double zd = static_cast<double>(z);
      const Eigen::Vector3d p_C((x - cam.model.cu) / cam.model.fx * zd,
                                (y - cam.model.cv) / cam.model.fy * zd, zd);
      if (!OnRobotSurface(R * p_C + t)) return 2;
    }
  }
  return any ? 1 : 0;
}

bool SemanticGrid::OnRobotSurface(const Eigen::Vector3d& p_W) const {
  // The volumes stick out of the real bodies by at most their radius' rounding (scenario::
  // RobotCapsules); a return that far inside or within free_margin_m outside is the robot's.
  const double tol = static_cast<double>(params_.free_margin_m);
  for (const Capsule& cap : robot_volumes_) {
    const Eigen::Vector3d ab = cap.b_W - cap.a_W;
    const double l2 = ab.squaredNorm();
    const double s = l2 > 1e-18 ? std::clamp((p_W - cap.a_W).dot(ab) / l2, 0.0, 1.0) : 0.0;
    if ((p_W - cap.a_W - s * ab).norm() <= cap.radius_m + tol) return true;
  }
  return false;
}

void SemanticGrid::ResolvePartial(CameraState& cam, std::size_t shard) {
  CameraState::Shard& sh = cam.shards[shard];
  const float h = params_.hit_half_depth_factor * static_cast<float>(spec_.cell_m);
  const int width = cam.model.width, height = cam.model.height;
  const float fr_u = static_cast<float>(cam.model.fx) * cam.footprint_r_m;
  const float fr_v = static_cast<float>(cam.model.fy) * cam.footprint_r_m;
  const float fx = static_cast<float>(cam.model.fx), fy = static_cast<float>(cam.model.fy);
  std::uint8_t* obs = obs_.data();
  const std::uint8_t* flags = flags_.data();
  for (std::size_t q = 0; q < sh.n_pending; ++q) {
    const CameraState::Pending& p = sh.pending[q];
    const std::uint8_t o = obs[p.cell];
    const float z = p.z_m;
    const int u = static_cast<int>(p.pixel % static_cast<std::uint32_t>(width));
    const int v = static_cast<int>(p.pixel / static_cast<std::uint32_t>(width));
    if (p.rim_fallback != 0) {
      // Does a ray of the rim end in the cell? Then it is not seen through: a (weak) hit, which
      // a clear view of another camera turns unknown rather than occupied. The scan cannot
      // change the outcome of a background or strongly hit cell. (Robot cells are scanned: a
      // hit robot cell next to a person's cells is theirs, ClaimForPeople.)
      const std::uint8_t fl = flags[p.cell];
      if ((fl & kBackgroundFlag) || ((fl & kRobotFlag) && !(fl & kClaimableFlag)) ||
          (o & kStrongHit)) {
        obs[p.cell] = static_cast<std::uint8_t>(o | p.rim_fallback);
        continue;
      }
      const int du = RimHalfWidth(fx, cam.rim_r_m, z, h), dv = RimHalfWidth(fy, cam.rim_r_m, z, h);
      const bool rim_hit =
          cam.pyramid.AnyInRange(cam.depth, std::max(0, u - du), std::min(width - 1, u + du),
                                 std::max(0, v - dv), std::min(height - 1, v + dv), z - h, z + h);
      obs[p.cell] = static_cast<std::uint8_t>(o | (rim_hit ? kHit : p.rim_fallback));
      continue;
    }
    // The scan cannot change the outcome when the cell's label is fixed (background; not
    // robot: a hit robot cell next to a person's cells is theirs), a ray already ends in it, or
    // some ray ends near it and no camera sees clearly through it; nor its colour when a nearer
    // hit already coloured it.
    const bool colour_may_change = cam.bgr != nullptr && (!(o & kHit) || z < hit_z_[p.cell]);
    const std::uint8_t fl = flags[p.cell];
    const bool outcome_fixed = (fl & kBackgroundFlag) ||
                               ((fl & kRobotFlag) && !(fl & kClaimableFlag)) || (o & kStrongHit) ||
                               ((o & kHit) && !(o & kMiss));
    if (outcome_fixed && !colour_may_change) continue;
    // Exact footprint scan: does a ray of the footprint end inside the cell? Keeps limbs in
    // front of a body, and silhouette rims, hit.
    const int du = static_cast<int>(fr_u / z), dv = static_cast<int>(fr_v / z);
    const int u0 = std::max(0, u - du), u1 = std::min(width - 1, u + du);
    const int v0 = std::max(0, v - dv), v1 = std::min(height - 1, v + dv);
    if (!cam.pyramid.AnyInRange(cam.depth, u0, u1, v0, v1, z - h, z + h)) {
      // Hidden in part by the robot itself only (its fixed torso or head, the surface of its
      // arm): this camera does not see that part of the cell, and nothing else is in front of
      // it. It is not observed by this camera (knowledge ages; another camera's view decides),
      // not partly hidden.
      // (No nearer return in the footprint: the coarse window's occluder is in the rim, the
      // box holding the image of the whole cell, or outside it: then, when no ray of the rim
      // ends in the cell either, nothing hides or fills any part of the cell.)
      const int ru = RimHalfWidth(fx, cam.rim_r_m, z, h), rv = RimHalfWidth(fy, cam.rim_r_m, z, h);
      const int r_u0 = std::max(0, u - ru), r_u1 = std::min(width - 1, u + ru);
      const int r_v0 = std::max(0, v - rv), r_v1 = std::min(height - 1, v + rv);
      int occluders = OccludedByStaticOrRobot(cam, u0, u1, v0, v1, z - h);
      if (occluders == 0) {
        occluders = OccludedByStaticOrRobot(cam, r_u0, r_u1, r_v0, r_v1, z - h);
        if (occluders == 0 &&
            cam.pyramid.AnyInRange(cam.depth, r_u0, r_u1, r_v0, r_v1, z - h, z + h))
          occluders = 2;
      }
      const bool known_occluders_only = occluders != 2;
      // A robot cell's label does not depend on the bits, only its claim by a person does
      // (ClaimForPeople: hit cells), for which a ray of its rim ending in it is enough.
      const bool robot_rim_hit =
          (fl & kClaimableFlag) &&
          cam.pyramid.AnyInRange(cam.depth, std::max(0, u - ru), std::min(width - 1, u + ru),
                                 std::max(0, v - rv), std::min(height - 1, v + rv), z - h, z + h);
      obs[p.cell] = static_cast<std::uint8_t>(o | (known_occluders_only ? 0 : kPartial) |
                                              (robot_rim_hit ? kHit : 0));
      continue;
    }
    if (colour_may_change) {
      const cv::Vec3b px = cam.bgr->at<cv::Vec3b>(static_cast<int>(p.pixel));
      colour_[p.cell] = {px[2], px[1], px[0]};
      hit_z_[p.cell] = z;
    }
    obs[p.cell] = static_cast<std::uint8_t>(o | kHit | kStrongHit);
  }
  sh.n_pending = 0;
}

void SemanticGrid::FuseLidar(const PlanarLidar& lidar, std::span<const float> ranges_m) {
  const double a = spec_.cell_m;
  const Eigen::Vector3d o = lidar.X_WL.translation();
  const Eigen::Vector3d lo = spec_.origin_0;
  const Eigen::Vector3d hi =
      spec_.origin_0 + a * Eigen::Vector3d(spec_.dims[0], spec_.dims[1], spec_.dims[2]);
  for (std::size_t b = 0; b < ranges_m.size(); ++b) {
    const double r = ranges_m[b];
    if (!(r > 0.0) || r > lidar.max_range_m) continue;
    const double ang = lidar.angle_min_rad + static_cast<double>(b) * lidar.angle_increment_rad;
    const Eigen::Vector3d d =
        lidar.X_WL.linear() * Eigen::Vector3d(std::cos(ang), std::sin(ang), 0.0);
    // Clip [0, r] to the grid box (slabs).
    double t0 = 0.0, t1 = r;
    for (int ax = 0; ax < 3 && t0 <= t1; ++ax) {
      if (std::abs(d[ax]) < 1e-12) {
        if (o[ax] < lo[ax] || o[ax] >= hi[ax]) t1 = -1.0;
        continue;
      }
      double ta = (lo[ax] - o[ax]) / d[ax], tb = (hi[ax] - o[ax]) / d[ax];
      if (ta > tb) std::swap(ta, tb);
      t0 = std::max(t0, ta);
      t1 = std::min(t1, tb);
    }
    if (t0 > t1) continue;
    const double step = 0.5 * a;
    // Free up to a full cell diagonal (not h) short of the return: a sample 0.87 a before the
    // surface can still lie in the cell that holds it when the beam crosses the cell diagonally.
    const double t_end =
        std::min(t1, r - std::sqrt(3.0) * a - static_cast<double>(params_.free_margin_m));
    // March in grid units (the [t0, t1] part is inside the grid box; clamp for rounding).
    const Eigen::Vector3d q0 = (o - lo) / a, dq = d / a;
    for (double t = t0; t < t_end; t += step) {
      const Eigen::Vector3d q = q0 + t * dq;
      const int i = std::clamp(static_cast<int>(q.x()), 0, spec_.dims[0] - 1);
      const int j = std::clamp(static_cast<int>(q.y()), 0, spec_.dims[1] - 1);
      const int k = std::clamp(static_cast<int>(q.z()), 0, spec_.dims[2] - 1);
      obs_[spec_.Flat(i, j, k)] |= kLidarMiss;
    }
    if (auto c = spec_.CellOf(o + r * d)) obs_[*c] |= kHit;
  }
}

absl::Status SemanticGrid::SetFixedRobot(const std::vector<std::uint32_t>& cells) {
  if (updated_)
    return absl::FailedPreconditionError("the fixed robot is set before the first update");
  for (std::uint32_t c : cells) {
    if (c >= spec_.Cells()) {
      return absl::InvalidArgumentError(absl::StrCat("fixed robot cell ", c, " out of range"));
    }
    if (flags_[c] & kBackgroundFlag) {
      return absl::InvalidArgumentError(absl::StrCat("fixed robot cell ", c, " is background"));
    }
  }
  fixed_robot_.assign(spec_.Cells(), 0);
  for (std::uint32_t c : cells) {
    fixed_robot_[c] = 1;
    flags_[c] |= kRobotFlag;
  }
  return absl::OkStatus();
}

namespace {

/// Calls fn(cell) for every cell of `spec` whose centre is within `r` of the capsule's axis.
template <typename Fn>
void ForEachCellInCapsule(const grid::WorkspaceGrid& spec, const Capsule& cap, double r, Fn&& fn) {
  const double a = spec.cell_m;
  const Eigen::Vector3d lo_W = cap.a_W.cwiseMin(cap.b_W) - Eigen::Vector3d::Constant(r);
  const Eigen::Vector3d hi_W = cap.a_W.cwiseMax(cap.b_W) + Eigen::Vector3d::Constant(r);
  const Eigen::Vector3d lo = (lo_W - spec.origin_0) / a, hi = (hi_W - spec.origin_0) / a;
  const int i0 = std::max(0, static_cast<int>(std::floor(lo.x())));
  const int j0 = std::max(0, static_cast<int>(std::floor(lo.y())));
  const int k0 = std::max(0, static_cast<int>(std::floor(lo.z())));
  const int i1 = std::min(spec.dims[0] - 1, static_cast<int>(std::floor(hi.x())));
  const int j1 = std::min(spec.dims[1] - 1, static_cast<int>(std::floor(hi.y())));
  const int k1 = std::min(spec.dims[2] - 1, static_cast<int>(std::floor(hi.z())));
  const Eigen::Vector3d ab = cap.b_W - cap.a_W;
  const double l2 = ab.squaredNorm();
  for (int k = k0; k <= k1; ++k) {
    for (int j = j0; j <= j1; ++j) {
      for (int i = i0; i <= i1; ++i) {
        const Eigen::Vector3d p = spec.origin_0 + a * Eigen::Vector3d(i + 0.5, j + 0.5, k + 0.5);
        const double s = l2 > 1e-18 ? std::clamp((p - cap.a_W).dot(ab) / l2, 0.0, 1.0) : 0.0;
        if ((p - cap.a_W - s * ab).squaredNorm() <= r * r)
          fn(static_cast<std::uint32_t>(spec.Flat(i, j, k)));
      }
    }
  }
}

}  // namespace

void SemanticGrid::MarkRobot(const std::vector<Capsule>& robot_W) {
  for (std::uint32_t c : robot_cells_) {
    const bool fixed = !fixed_robot_.empty() && fixed_robot_[c] != 0;
    flags_[c] &=
        static_cast<std::uint8_t>(~(fixed ? kClaimableFlag : (kRobotFlag | kClaimableFlag)));
  }
  robot_cells_.clear();
  robot_volumes_ = robot_W;
  for (const Capsule& cap : robot_W) {
    ForEachCellInCapsule(spec_, cap, cap.radius_m + params_.robot_margin_m, [&](std::uint32_t c) {
      if (flags_[c] & kRobotFlag) return;
      flags_[c] |= kRobotFlag;
      robot_cells_.push_back(c);
    });
  }
}

void SemanticGrid::LabelRobotShadow(const std::vector<Capsule>& robot_cspace_W) {
  std::uint8_t* next = next_labels_.data();
  for (const Capsule& cap : robot_cspace_W) {
    ForEachCellInCapsule(spec_, cap, cap.radius_m, [&](std::uint32_t c) {
      if (next[c] == L(CellLabel::kUnknown)) next[c] = L(CellLabel::kRobot);
    });
  }
}

void SemanticGrid::MarkClaimable() {
  // Claims need a person's cells next to the robot cell: this update's people (LabelHumans grows
  // them inside their reach, a claim chain leaves it by at most ClaimRounds() steps of one cell,
  // sqrt(2) a across a column, plus the neighbour it starts from) or, when what appears is human
  // (LabelNewObstaclesHuman), anything anywhere.
  const bool anywhere = NewObstacleWindowS() > 0.0;
  if (!anywhere && people_.empty()) return;
  const double a = spec_.cell_m;
  const double reach = params_.person_reach_radius_m + (ClaimRounds() + 1) * 1.5 * a;
  for (std::uint32_t c : robot_cells_) {
    bool claimable = anywhere;
    const std::array<int, 3> ijk = spec_.Unflat(c);
    const double x = spec_.origin_0.x() + a * (ijk[0] + 0.5);
    const double y = spec_.origin_0.y() + a * (ijk[1] + 0.5);
    for (std::size_t p = 0; p < people_.size() && !claimable; ++p) {
      claimable = (Eigen::Vector2d(x, y) - people_[p].position_W).squaredNorm() <= reach * reach;
    }
    if (claimable) flags_[c] |= kClaimableFlag;
  }
}

void SemanticGrid::LabelHumans() {
  human_owner_.clear();
  const double a = spec_.cell_m;
  std::vector<std::uint32_t> queue;
  struct Seed {
    std::uint32_t cell;
    double x, y;  // relative to the track
    bool high;    // at least person_support_min_height_m above the floor
  };
  std::vector<Seed> seeds;
  for (TrackedPerson& person : people_) {
    ++stamp_counter_;
    if (stamp_counter_ == 0) {
      std::fill(visit_stamp_.begin(), visit_stamp_.end(), 0u);
      stamp_counter_ = 1;
    }
    const Eigen::Vector2d c = person.position_W;
    const double reach2 = params_.person_reach_radius_m * params_.person_reach_radius_m;
    const double seed2 = params_.person_seed_radius_m * params_.person_seed_radius_m;
    const double z_top = params_.floor_z_m + params_.person_height_m;
    const double z_support = params_.floor_z_m + params_.person_support_min_height_m;
    auto in_reach = [&](int i, int j, int k) {
      const double x = spec_.origin_0.x() + (i + 0.5) * a - c.x();
      const double y = spec_.origin_0.y() + (j + 0.5) * a - c.y();
      return x * x + y * y <= reach2 && spec_.origin_0.z() + (k + 0.5) * a <= z_top;
    };
    // Seed disc candidates: obstacle cells within person_seed_radius_m of the track.
    seeds.clear();
    const int r_cells = static_cast<int>(std::ceil(params_.person_seed_radius_m / a));
    const int ci = static_cast<int>(std::floor((c.x() - spec_.origin_0.x()) / a));
    const int cj = static_cast<int>(std::floor((c.y() - spec_.origin_0.y()) / a));
    for (int k = 0; k < spec_.dims[2]; ++k) {
      if (spec_.origin_0.z() + (k + 0.5) * a > z_top) break;
      for (int j = std::max(0, cj - r_cells); j <= std::min(spec_.dims[1] - 1, cj + r_cells); ++j) {
        for (int i = std::max(0, ci - r_cells); i <= std::min(spec_.dims[0] - 1, ci + r_cells);
             ++i) {
          const double x = spec_.origin_0.x() + (i + 0.5) * a - c.x();
          const double y = spec_.origin_0.y() + (j + 0.5) * a - c.y();
          if (x * x + y * y > seed2) continue;
          const std::uint32_t idx = spec_.Flat(i, j, k);
          if (next_labels_[idx] == L(CellLabel::kObstacle)) {
            seeds.push_back({idx, x, y, spec_.origin_0.z() + (k + 0.5) * a >= z_support});
          }
        }
      }
    }
    queue.clear();
    int support = 0;
    Eigen::Vector2d support_xy = Eigen::Vector2d::Zero();  // relative to c
    for (const Seed& sd : seeds) {
      visit_stamp_[sd.cell] = stamp_counter_;
      queue.push_back(sd.cell);
      if (sd.high && !(flags_[sd.cell] & kPriorObstacleFlag)) {
        ++support;
        support_xy += Eigen::Vector2d(sd.x, sd.y);
      }
    }
    for (std::size_t q = 0; q < queue.size(); ++q) {
      const std::uint32_t idx = queue[q];
      next_labels_[idx] = L(CellLabel::kHuman);
      human_owner_.emplace_back(idx, person.id);
      const std::array<int, 3> ijk = spec_.Unflat(idx);
      for (int dk = -1; dk <= 1; ++dk) {
        const int k = ijk[2] + dk;
        if (k < 0 || k >= spec_.dims[2]) continue;
        for (int dj = -1; dj <= 1; ++dj) {
          const int j = ijk[1] + dj;
          if (j < 0 || j >= spec_.dims[1]) continue;
          for (int di = -1; di <= 1; ++di) {
            const int i = ijk[0] + di;
            if (i < 0 || i >= spec_.dims[0]) continue;
            const std::uint32_t n = spec_.Flat(i, j, k);
            if (visit_stamp_[n] == stamp_counter_ || next_labels_[n] != L(CellLabel::kObstacle) ||
                (flags_[n] & kPriorObstacleFlag) || !in_reach(i, j, k)) {
              continue;
            }
            visit_stamp_[n] = stamp_counter_;
            queue.push_back(n);
          }
        }
      }
    }
    person.human_cells = static_cast<int>(queue.size());
    if (support >= params_.person_support_cells)
      tracker_.Support(person.id, c + support_xy / support);
  }
  std::sort(human_owner_.begin(), human_owner_.end());
}

void SemanticGrid::ClaimForPeople() {
  if (people_.empty() && NewObstacleWindowS() <= 0.0) return;
  std::vector<std::uint32_t> pending;
  for (std::uint32_t c : robot_cells_) {
    if ((obs_[c] & kHit) && next_labels_[c] != L(CellLabel::kHuman)) pending.push_back(c);
  }
  // The background margin only for tracked people (seen by the LiDAR, bounded by their reach):
  // what merely appeared (new_obstacles_human_s) would spread over a table's surface.
  if (!people_.empty()) {
    for (std::uint32_t c : background_margin_) {
      if (obs_[c] & kHit) pending.push_back(c);
    }
  }
  if (pending.empty()) return;
  std::vector<std::pair<std::uint32_t, int>> claimed;  // (cell, owner) of this round
  const int rounds = ClaimRounds();
  for (int round = 0; round < rounds && !pending.empty(); ++round) {
    claimed.clear();
    std::size_t kept = 0;
    for (std::uint32_t c : pending) {
      const std::array<int, 3> u = spec_.Unflat(c);
      const Eigen::Vector3i ijk(u[0], u[1], u[2]);
      std::optional<std::uint32_t> from;
      for (int dk = -1; dk <= 1 && !from; ++dk) {
        const int k = ijk.z() + dk;
        if (k < 0 || k >= spec_.dims[2]) continue;
        for (int dj = -1; dj <= 1 && !from; ++dj) {
          const int j = ijk.y() + dj;
          if (j < 0 || j >= spec_.dims[1]) continue;
          for (int di = -1; di <= 1; ++di) {
            const int i = ijk.x() + di;
            if (i < 0 || i >= spec_.dims[0]) continue;
            const std::uint32_t n = spec_.Flat(i, j, k);
            if (next_labels_[n] == L(CellLabel::kHuman)) {
              from = n;
              break;
            }
          }
        }
      }
      const int owner = from ? person_of(*from) : -1;
      if (from && (owner >= 0 || next_labels_[c] == L(CellLabel::kRobot))) {
        claimed.emplace_back(c, owner);
      } else {
        pending[kept++] = c;
      }
    }
    pending.resize(kept);
    if (claimed.empty()) break;  // claims only spread from the cells claimed last round
    // Labels change after the round: the result does not depend on the order of the cells.
    const std::size_t owned = human_owner_.size();
    for (const auto& [c, owner] : claimed) {
      next_labels_[c] = L(CellLabel::kHuman);
      if (owner < 0) continue;
      human_owner_.emplace_back(c, owner);
      for (TrackedPerson& p : people_) p.human_cells += p.id == owner ? 1 : 0;
    }
    // human_owner_ stays sorted: the round's claims (new cells) merged in.
    const auto mid = human_owner_.begin() + static_cast<std::ptrdiff_t>(owned);
    std::sort(mid, human_owner_.end());
    std::inplace_merge(human_owner_.begin(), mid, human_owner_.end());
  }
}

int SemanticGrid::ClaimRounds() const {
  return static_cast<int>(std::ceil(params_.robot_margin_m / spec_.cell_m)) + 2;
}

double SemanticGrid::NewObstacleWindowS() const {
  if (params_.new_obstacles_human_s >= 0.0) return params_.new_obstacles_human_s;
  return lidars_.empty() ? 5.0 : 0.0;
}

void SemanticGrid::LabelNewObstaclesHuman(std::int64_t stamp_ns) {
  const float now_s = static_cast<float>(static_cast<double>(stamp_ns - first_stamp_ns_) * 1e-9);
  const bool warming_up = now_s < static_cast<float>(params_.new_obstacle_warmup_s);
  const float window_s = static_cast<float>(NewObstacleWindowS());
  if (appeared_s_.empty()) appeared_s_.assign(spec_.Cells(), -kInf);
  std::uint8_t* next = next_labels_.data();
  util::ParallelFor(kShards, params_.threads, [&](std::int64_t shard) {
    const std::size_t n = spec_.Cells();
    const std::size_t end = n * static_cast<std::size_t>(shard + 1) / kShards;
    for (std::size_t i = n * static_cast<std::size_t>(shard) / kShards; i < end; ++i) {
      if (next[i] != L(CellLabel::kObstacle)) continue;
      const bool was_occupied =
          labels_[i] == L(CellLabel::kObstacle) || labels_[i] == L(CellLabel::kHuman);
      if (!was_occupied) appeared_s_[i] = warming_up ? -kInf : now_s;
      if (now_s - appeared_s_[i] <= window_s) next[i] = L(CellLabel::kHuman);
    }
  });
}

absl::Status SemanticGrid::Validate(const FrameInput& frame) const {
  if (updated_ && frame.stamp_ns < last_stamp_ns_) {
    return absl::InvalidArgumentError(
        absl::StrCat("frame at ", frame.stamp_ns, " ns is older than ", last_stamp_ns_));
  }
  for (const DepthFrame& d : frame.depth) {
    if (d.camera < 0 || d.camera >= static_cast<int>(cameras_.size())) {
      return absl::InvalidArgumentError(absl::StrCat("unknown camera ", d.camera));
    }
    for (const DepthFrame& other : frame.depth) {
      if (&other != &d && other.camera == d.camera) {
        return absl::InvalidArgumentError(absl::StrCat("camera ", d.camera, " twice in one frame"));
      }
    }
    const PinholeCamera& m = cameras_[d.camera]->model;
    if (d.depth_m.size() != static_cast<std::size_t>(m.width) * m.height) {
      return absl::InvalidArgumentError(absl::StrCat("camera ", d.camera, ": ", d.depth_m.size(),
                                                     " depths for ", m.width, "x", m.height));
    }
    if (d.bgr != nullptr && (d.bgr->type() != CV_8UC3 || d.bgr->cols != m.width ||
                             d.bgr->rows != m.height || !d.bgr->isContinuous())) {
      return absl::InvalidArgumentError(absl::StrCat("camera ", d.camera, ": bad BGR image"));
    }
  }
  for (const LidarFrame& l : frame.lidar) {
    if (l.lidar < 0 || l.lidar >= static_cast<int>(lidars_.size())) {
      return absl::InvalidArgumentError(absl::StrCat("unknown lidar ", l.lidar));
    }
    if (l.ranges_m.size() != static_cast<std::size_t>(lidars_[l.lidar].num_beams)) {
      return absl::InvalidArgumentError(absl::StrCat("lidar ", l.lidar, ": ", l.ranges_m.size(),
                                                     " ranges, expected ",
                                                     lidars_[l.lidar].num_beams));
    }
  }
  for (const auto* volumes : {&frame.robot_W, &frame.robot_cspace_W}) {
    for (const Capsule& c : *volumes) {
      if (!Finite(c.a_W) || !Finite(c.b_W) || !std::isfinite(c.radius_m) || c.radius_m < 0) {
        return absl::InvalidArgumentError(volumes == &frame.robot_W
                                              ? "non-finite robot volume"
                                              : "non-finite robot_cspace_W volume");
      }
    }
  }
  return absl::OkStatus();
}

void SemanticGrid::FuseCameras(const FrameInput& frame) {
  // Pyramids, then shards of disjoint cells (each fuses every camera in frame order, then
  // resolves its partly hidden cells): the same result as one thread, bit for bit.
  const int threads = params_.threads;
  util::ParallelFor(static_cast<std::int64_t>(frame.depth.size()), threads, [&](std::int64_t k) {
    const DepthFrame& d = frame.depth[static_cast<std::size_t>(k)];
    PrepareCamera(*cameras_[d.camera], d);
  });
  util::ParallelFor(kShards, threads, [&](std::int64_t shard) {
    for (const DepthFrame& d : frame.depth)
      FuseCamera(*cameras_[d.camera], static_cast<std::size_t>(shard));
    for (const DepthFrame& d : frame.depth)
      ResolvePartial(*cameras_[d.camera], static_cast<std::size_t>(shard));
  });
}

bool SemanticGrid::VetoesLeg(const Eigen::Vector3d& p_W) const {
  if (const auto c = spec_.CellOf(p_W); c && (flags_[*c] & (kBackgroundFlag | kRobotFlag)) != 0)
    return true;
  constexpr double kLegColumnM = 0.8;
  const double a = spec_.cell_m;
  const Eigen::Vector3d q = (p_W - spec_.origin_0) / a;
  const int i = static_cast<int>(std::floor(q.x())), j = static_cast<int>(std::floor(q.y()));
  if (i < 0 || j < 0 || i >= spec_.dims[0] || j >= spec_.dims[1]) return false;
  const int k0 = std::max(0, static_cast<int>(std::floor(q.z())));
  const int k1 = std::min(spec_.dims[2] - 1, static_cast<int>(std::floor(q.z() + kLegColumnM / a)));
  for (int k = k0; k <= k1; ++k) {
    if (flags_[spec_.Flat(i, j, k)] & kBackgroundFlag) return true;
  }
  return false;
}

void SemanticGrid::FuseLidars(const FrameInput& frame) {
  for (const LidarFrame& l : frame.lidar) FuseLidar(lidars_[l.lidar], l.ranges_m);
}

std::vector<LegDetection> SemanticGrid::DetectLegs(const FrameInput& frame) const {
  std::vector<LegDetection> detections;
  for (const LidarFrame& l : frame.lidar) {
    const PlanarLidar& lidar = lidars_[l.lidar];
    std::vector<LegDetection> d = detector_.Detect(
        lidar, l.ranges_m, [this](const Eigen::Vector3d& p_W) { return VetoesLeg(p_W); });
    detections.insert(detections.end(), d.begin(), d.end());
  }
  return detections;
}

void SemanticGrid::MarkReachColumns() {
  const std::size_t n_col = static_cast<std::size_t>(spec_.dims[0]) * spec_.dims[1];
  reach_col_.assign(n_col, 0);
  const double reach2 = params_.person_reach_radius_m * params_.person_reach_radius_m;
  for (const TrackedPerson& p : people_) {
    for (int j = 0; j < spec_.dims[1]; ++j) {
      // Same arithmetic as CellCenter.
      const double y = spec_.origin_0.y() + spec_.cell_m * (static_cast<double>(j) + 0.5);
      const double dy = y - p.position_W.y();
      std::uint8_t* row = reach_col_.data() + static_cast<std::size_t>(j) * spec_.dims[0];
      for (int i = 0; i < spec_.dims[0]; ++i) {
        const double x = spec_.origin_0.x() + spec_.cell_m * (static_cast<double>(i) + 0.5);
        const double dx = x - p.position_W.x();
        if (dx * dx + dy * dy <= reach2) row[i] = 1;
      }
    }
  }
}

void SemanticGrid::UpdateCells(float dt_s) {
  const cell::Rule rule{.hit_increment = params_.hit_increment,
                        .miss_decrement = params_.miss_decrement,
                        .loss = params_.knowledge_loss_per_s * dt_s,
                        .partial_loss = params_.partial_knowledge_loss,
                        .knowledge_threshold = params_.knowledge_threshold,
                        .occupied_threshold = params_.occupied_threshold,
                        .free_threshold = params_.free_threshold};
  const std::size_t n = spec_.Cells();
  const std::size_t n_col = static_cast<std::size_t>(spec_.dims[0]) * spec_.dims[1];
  const std::uint8_t* obs = obs_.data();
  std::uint8_t* flags = flags_.data();
  float* occ_p = occ_.data();
  float* know_p = know_.data();
  std::uint8_t* next = next_labels_.data();
  const std::uint8_t* reach = reach_col_.data();
  const bool mark_prior = params_.grow_only_into_new_obstacles;
  // Cells are independent here: kShards index ranges in parallel.
  util::ParallelFor(kShards, params_.threads, [&](std::int64_t shard) {
    const std::size_t begin = n * static_cast<std::size_t>(shard) / kShards;
    const std::size_t end = n * static_cast<std::size_t>(shard + 1) / kShards;
    cell::StepCells(end - begin, obs + begin, flags + begin, kBackgroundFlag, kRobotFlag, rule,
                    occ_p + begin, know_p + begin, next + begin);
    if (!mark_prior) return;
    // An obstacle cell out of every person's reach is a prior obstacle, a cell that is no
    // obstacle is not; background cells keep their flags. Branch-free, one grid layer (a run
    // of columns) at a time.
    for (std::size_t i = begin; i < end;) {
      const std::size_t col = i % n_col, len = std::min(end - i, n_col - col);
      std::uint8_t* f = flags + i;
      const std::uint8_t* lab = next + i;
      const std::uint8_t* r = reach + col;
      for (std::size_t k = 0; k < len; ++k) {
        const std::uint8_t keep = static_cast<std::uint8_t>(-((f[k] & kBackgroundFlag) != 0));
        const std::uint8_t obstacle =
            static_cast<std::uint8_t>(-(lab[k] == L(CellLabel::kObstacle)));
        const std::uint8_t prior = static_cast<std::uint8_t>(obstacle & (r[k] == 0 ? 0xff : 0));
        const std::uint8_t stepped = static_cast<std::uint8_t>(
            (f[k] & ~(kPriorObstacleFlag & ~obstacle)) | (kPriorObstacleFlag & prior));
        f[k] = static_cast<std::uint8_t>((keep & f[k]) | (~keep & stepped));
      }
      i += len;
    }
  });
}

absl::StatusOr<GridUpdate> SemanticGrid::Update(const FrameInput& frame) {
  // Validate everything before touching the grid.
  if (absl::Status st = Validate(frame); !st.ok()) return st;
  const float dt_s =
      updated_ ? static_cast<float>(static_cast<double>(frame.stamp_ns - last_stamp_ns_) * 1e-9)
               : 0.0f;
  if (!updated_) {
    first_stamp_ns_ = frame.stamp_ns;
    PrepareStaticOcclusion();
  }
  last_stamp_ns_ = frame.stamp_ns;
  updated_ = true;

  std::memset(obs_.data(), 0, obs_.size());
  MarkReachColumns();  // people of the last update
  MarkRobot(frame.robot_W);
  // People first (the legs read only the scans and the robot and background flags): the robot
  // cells they may claim are the only robot cells the camera pass scans.
  tracker_.Update(static_cast<double>(frame.stamp_ns) * 1e-9, DetectLegs(frame));
  people_ = tracker_.people();
  MarkClaimable();
  FuseCameras(frame);
  FuseLidars(frame);
  UpdateCells(dt_s);
  LabelRobotShadow(frame.robot_cspace_W);
  LabelHumans();
  if (NewObstacleWindowS() > 0.0) LabelNewObstaclesHuman(frame.stamp_ns);
  ClaimForPeople();

  GridUpdate out;
  out.stamp_ns = frame.stamp_ns;
  cell::AppendChanges(labels_, next_labels_, &out.changes);
  labels_.swap(next_labels_);
  out.people = people_;
  return out;
}

namespace cell {

void StepCells(std::size_t n, const std::uint8_t* obs, const std::uint8_t* flags,
               std::uint8_t background_bit, std::uint8_t robot_bit, const Rule& rule,
               float* occupancy, float* knowledge, std::uint8_t* labels) {
  std::size_t i = 0;
#if defined(__SSE2__)
  // Step's branches as masks, four cells a lane each. std::max(a, b) is _mm_max_ps(b, a) and
  // std::min(a, b) is _mm_min_ps(b, a), bit for bit (signed zeros included).
  const __m128i zero = _mm_setzero_si128();
  auto bit = [&](__m128i v, std::uint8_t b) {  // all ones where (v & b) != 0
    const __m128i m = _mm_set1_epi32(b);
    return _mm_castsi128_ps(_mm_cmpeq_epi32(_mm_and_si128(v, m), m));
  };
  auto select = [](__m128 m, __m128 a, __m128 b) {  // m ? a : b
    return _mm_or_ps(_mm_and_ps(m, a), _mm_andnot_ps(m, b));
  };
  auto lanes = [&](const std::uint8_t* p) {  // four bytes as four int32 lanes
    std::int32_t w;
    std::memcpy(&w, p, 4);
    return _mm_unpacklo_epi16(_mm_unpacklo_epi8(_mm_cvtsi32_si128(w), zero), zero);
  };
  const __m128 one = _mm_set1_ps(1.0f), fzero = _mm_setzero_ps(), prior = _mm_set1_ps(kPrior);
  const __m128 inc = _mm_set1_ps(rule.hit_increment), dec = _mm_set1_ps(rule.miss_decrement);
  const __m128 loss = _mm_set1_ps(rule.loss);
  const __m128 ploss = _mm_set1_ps(std::max(rule.loss, rule.partial_loss));
  const __m128 k_thr = _mm_set1_ps(rule.knowledge_threshold);
  const __m128 o_thr = _mm_set1_ps(rule.occupied_threshold);
  const __m128 f_thr = _mm_set1_ps(rule.free_threshold);
  const __m128 all = _mm_castsi128_ps(_mm_set1_epi32(-1));
  const __m128i l_unknown = _mm_set1_epi32(static_cast<int>(CellLabel::kUnknown));
  const __m128i l_free = _mm_set1_epi32(static_cast<int>(CellLabel::kFree));
  const __m128i l_robot = _mm_set1_epi32(static_cast<int>(CellLabel::kRobot));
  const __m128i l_bg = _mm_set1_epi32(static_cast<int>(CellLabel::kBackground));
  const __m128i l_obst = _mm_set1_epi32(static_cast<int>(CellLabel::kObstacle));
  auto select_i = [](__m128 m, __m128i a, __m128i b) {
    const __m128i mi = _mm_castps_si128(m);
    return _mm_or_si128(_mm_and_si128(mi, a), _mm_andnot_si128(mi, b));
  };
  for (; i + 4 <= n; i += 4) {
    const __m128i o = lanes(obs + i), fl = lanes(flags + i);
    const __m128 occ = _mm_loadu_ps(occupancy + i), know = _mm_loadu_ps(knowledge + i);
    const __m128 hit = bit(o, kHit), strong = bit(o, kStrongHit), miss = bit(o, kMiss);
    const __m128 partial = bit(o, kPartial), weak = bit(o, kWeakMiss), lidar = bit(o, kLidarMiss);
    const __m128 occupied = _mm_cmpge_ps(occ, o_thr);
    const __m128 clear =
        _mm_or_ps(_mm_or_ps(miss, weak), _mm_andnot_ps(_mm_and_ps(occupied, partial), lidar));
    const __m128 c1 = _mm_and_ps(_mm_andnot_ps(strong, hit), miss);  // weak hit, seen through
    const __m128 c2 = _mm_andnot_ps(c1, hit);                        // hit
    const __m128 not_hit = _mm_xor_ps(hit, all);
    const __m128 c3 = _mm_and_ps(_mm_and_ps(not_hit, clear),
                                 _mm_andnot_ps(occupied, partial));   // partly hidden, not occupied
    const __m128 c4 = _mm_andnot_ps(c3, _mm_and_ps(not_hit, clear));  // cleared
    const __m128 seen = _mm_or_ps(hit, clear);
    __m128 n_occ = select(_mm_or_ps(c1, c3), _mm_max_ps(prior, occ), occ);
    n_occ = select(c2, _mm_min_ps(_mm_add_ps(occ, inc), one), n_occ);
    n_occ = select(c4, _mm_max_ps(_mm_sub_ps(occ, dec), fzero), n_occ);
    __m128 n_know =
        select(seen, one, _mm_max_ps(_mm_sub_ps(know, select(partial, ploss, loss)), fzero));
    const __m128 robot = bit(fl, robot_bit), bg = bit(fl, background_bit);
    n_occ = select(robot, prior, n_occ);
    n_know = select(robot, one, n_know);
    __m128i lab = select_i(_mm_cmple_ps(n_occ, f_thr), l_free, l_unknown);
    lab = select_i(_mm_cmpge_ps(n_occ, o_thr), l_obst, lab);
    lab = select_i(_mm_cmplt_ps(n_know, k_thr), l_unknown, lab);
    lab = select_i(robot, l_robot, lab);
    lab = select_i(bg, l_bg, lab);
    _mm_storeu_ps(occupancy + i, select(bg, occ, n_occ));
    _mm_storeu_ps(knowledge + i, select(bg, know, n_know));
    const std::int32_t packed =
        _mm_cvtsi128_si32(_mm_packus_epi16(_mm_packs_epi32(lab, zero), zero));
    std::memcpy(labels + i, &packed, 4);
  }
#endif
  for (; i < n; ++i) {
    if (flags[i] & background_bit) {
      labels[i] = static_cast<std::uint8_t>(CellLabel::kBackground);
      continue;
    }
    State st{occupancy[i], knowledge[i]};
    labels[i] = static_cast<std::uint8_t>(Step(obs[i], (flags[i] & robot_bit) != 0, rule, st));
    occupancy[i] = st.occupancy;
    knowledge[i] = st.knowledge;
  }
}

void AppendChanges(std::span<const std::uint8_t> before, std::span<const std::uint8_t> after,
                   std::vector<CellChange>* out) {
  const std::size_t n = std::min(before.size(), after.size());
  std::size_t i = 0;
  // Eight cells at a time: most of the grid does not change.
  for (; i + 8 <= n; i += 8) {
    std::uint64_t x, y;
    std::memcpy(&x, before.data() + i, 8);
    std::memcpy(&y, after.data() + i, 8);
    if (x == y) continue;
    for (std::size_t k = i; k < i + 8; ++k) {
      if (before[k] != after[k])
        out->push_back({static_cast<std::uint32_t>(k), static_cast<CellLabel>(after[k])});
    }
  }
  for (; i < n; ++i) {
    if (before[i] != after[i])
      out->push_back({static_cast<std::uint32_t>(i), static_cast<CellLabel>(after[i])});
  }
}

}  // namespace cell

}  // namespace ilot::perception
