// The Kruppa cascades meet real human appearance in rendered frames: bodies (vtest.avi walkers at
// every heading, rendered through the camera) 30-60 px long are classified as bodies by the
// detection pipeline, and windows of rendered ground with no body near almost never are.
#include <gtest/gtest.h>

#include <sar/detection/detector.hpp>
#include <sar/geo/projection.hpp>
#include <sar/sim/render.hpp>

#include <algorithm>
#include <cstdio>
#include <map>
#include <random>

using namespace sar;

namespace {

const geo::Geodetic kOrigin{55.7030, 13.4050, 60.0};

// Twelve bodies in a 3 x 4 grid, 7 m apart, headings 30 deg apart, on grass.
sim::World body_world() {
  const geo::LocalFrame frame(kOrigin);
  nlohmann::json bodies = nlohmann::json::array();
  for (int i = 0; i < 12; ++i) {
    const geo::Geodetic g = frame.to_geodetic({7.0 * (i / 4) - 7.0, 7.0 * (i % 4) - 10.5, 0.0});
    bodies.push_back({{"lat", g.lat_deg}, {"lon", g.lon_deg}, {"heading_deg", 30 * i}, {"kind", "person"}});
  }
  return sim::parse_world({{"origin", {{"lat", kOrigin.lat_deg}, {"lon", kOrigin.lon_deg}, {"alt_m", kOrigin.alt_m}}},
                           {"bodies", bodies}},
                          "cascade world");
}

// Frame k of a nadir pass: yaw and position change every frame.
geo::VehiclePose vehicle_at(int k, double altitude_m) {
  geo::VehiclePose v;
  v.position_ned_m = {0.3 * k, -0.2 * k, -altitude_m};
  v.attitude.yaw_rad = geo::deg_to_rad(45.0 * k);
  return v;
}
const geo::PtuAngles kDown{0.0, -M_PI / 2};
geo::CameraPose nadir_pose(int k, double altitude_m) { return geo::camera_pose(vehicle_at(k, altitude_m), kDown, {}); }
detection::FramePair render_pair(sim::Renderer& renderer, const geo::Camera& pal, int k, double altitude_m) {
  const geo::CameraPose pose = nadir_pose(k, altitude_m);
  return {renderer.thermal(pal, pose), renderer.colour(pal, pose), vehicle_at(k, altitude_m), kDown, 0.04 * k, {}};
}

// A PAL frame's bodies away from its edge (40 px: the colour window fits whole).
bool inside_pal(const geo::Camera& pal, const geo::CameraPose& pose, const Eigen::Vector3d& at) {
  const auto px = geo::project_to_pixel(pal, pose, at);
  return px && px->x() >= 40 && px->y() >= 40 && px->x() <= 728 && px->y() <= 536;
}

// The world's bodies a frame holds, and in how many of them a candidate within 1 m fired the
// cascade and was classified as a body.
struct BodyFrames {
  int bodies = 0, fired = 0, classified = 0;
  [[nodiscard]] double share() const { return static_cast<double>(classified) / std::max(1, bodies); }
};
template <class InView>
void count_body_frames(const detection::FrameResult& res, const sim::World& world, InView in_view, BodyFrames& n) {
  for (const auto& b : world.bodies) {
    if (!in_view(Eigen::Vector3d(b.position_ne_m.x(), b.position_ne_m.y(), 0.0))) continue;
    ++n.bodies;
    bool fired = false, classified = false;
    for (const auto& c : res.candidates) {
      if ((c.position_ned_m.head<2>() - b.position_ne_m).norm() >= 1.0) continue;
      fired = fired || c.classification.cascade_fired();
      classified = classified || c.classification.body();
    }
    n.fired += fired;
    n.classified += classified;
  }
}

}  // namespace

TEST(CascadeOnRendered, BodiesThirtyToSixtyPixelsAreClassifiedGroundRarely) {
  const auto video = sim::vtest_avi();
  if (!video) GTEST_SKIP() << "vtest.avi not found (Debian opencv-doc)";
  const sim::World world = body_world();
  const sim::Orthomosaic ortho(world, sim::recognisable_walkers(*video, detection::BodyClassifier::default_cascade_dir()));
  sim::Renderer renderer(ortho, world, {}, 7);
  const geo::Camera pal(geo::CameraIntrinsics::from_hfov(768, 576, geo::deg_to_rad(50.0)));
  const geo::LocalFrame frame(kOrigin);
  // The settings of data/missions/paper.json (docs/detection-config.md says why they differ from
  // the paper's minNeighbors 1 and scaleFactor 1.2).
  detection::DetectorConfig config;
  config.classifier.min_neighbors = 0;
  config.classifier.scale_factor = 1.1;
  detection::Detector detector({pal, {}, pal, {}}, frame, geo::Plane::level(0.0), config);
  detection::BodyClassifier classifier(detection::BodyClassifier::default_cascade_dir(), config.classifier);
  std::mt19937 rng(5);
  const double f_px = pal.intrinsics().fx_px;
  for (const double body_px : {30.0, 45.0, 60.0}) {
    const double altitude_m = 1.75 * f_px / body_px;
    BodyFrames n;
    int ground_windows = 0, ground_fired = 0;
    for (int k = 0; k < 8; ++k) {
      const geo::CameraPose pose = nadir_pose(k, altitude_m);
      const detection::FramePair pair = render_pair(renderer, pal, k, altitude_m);
      const detection::FrameResult res = detector.process(pair);
      ASSERT_TRUE(res) << res.reason;
      count_body_frames(res, world, [&](const Eigen::Vector3d& at) { return inside_pal(pal, pose, at); }, n);
      // Ground with no body near: windows of a body's size at random places and axes.
      for (int w = 0; w < 40; ++w) {
        const Eigen::Vector2d px(std::uniform_real_distribution<double>(80, 688)(rng),
                                 std::uniform_real_distribution<double>(80, 496)(rng));
        const auto hit = geo::locate_on_plane(pal, pose, px, geo::Plane::level(0.0));
        bool near_body = false;
        for (const auto& b : world.bodies) near_body = near_body || (hit.point_ned_m.head<2>() - b.position_ne_m).norm() < 2.5;
        if (near_body) continue;
        ++ground_windows;
        ground_fired += classifier
                            .classify(pair.colour, px, 1.8 * f_px / altitude_m,
                                      std::uniform_real_distribution<double>(-1.5, 1.5)(rng))
                            .body();
      }
    }
    std::printf("bodies %.0f px long (%.1f m up): %d of %d body frames classified (%.2f); ground: %d of %d windows\n",
                body_px, altitude_m, n.classified, n.bodies, n.share(), ground_fired, ground_windows);
    EXPECT_GT(n.bodies, 40);
    EXPECT_GE(n.share(), 0.75) << body_px << " px";
    EXPECT_GT(ground_windows, 150);
    EXPECT_LE(ground_fired, ground_windows / 100) << body_px << " px";
  }
}

// Animals of human temperature (the paper's distractors the colour classifier must reject): the
// thermal stage finds them, the classifier should rarely call them bodies.
TEST(CascadeOnRendered, AnimalsOfHumanTemperatureAreRarelyClassified) {
  const auto video = sim::vtest_avi();
  if (!video) GTEST_SKIP() << "vtest.avi not found (Debian opencv-doc)";
  const geo::LocalFrame frame(kOrigin);
  nlohmann::json animals = nlohmann::json::array();
  for (int i = 0; i < 12; ++i) {
    const geo::Geodetic g = frame.to_geodetic({7.0 * (i / 4) - 7.0, 7.0 * (i % 4) - 10.5, 0.0});
    animals.push_back({{"lat", g.lat_deg}, {"lon", g.lon_deg}, {"heading_deg", 30 * i}, {"kind", "animal"},
                       {"length_m", 1.0 + 0.05 * i}, {"width_m", 0.5}, {"temperature_c", 35}});
  }
  const sim::World world = sim::parse_world(
      {{"origin", {{"lat", kOrigin.lat_deg}, {"lon", kOrigin.lon_deg}, {"alt_m", kOrigin.alt_m}}},
       {"distractors", animals}},
      "animal world");
  const sim::Orthomosaic ortho(world, sim::recognisable_walkers(*video, detection::BodyClassifier::default_cascade_dir()));
  sim::Renderer renderer(ortho, world, {}, 7);
  const geo::Camera pal(geo::CameraIntrinsics::from_hfov(768, 576, geo::deg_to_rad(50.0)));
  detection::DetectorConfig config;
  config.classifier.min_neighbors = 0;
  config.classifier.scale_factor = 1.1;
  detection::Detector detector({pal, {}, pal, {}}, frame, geo::Plane::level(0.0), config);
  const double f_px = pal.intrinsics().fx_px;
  for (const double body_px : {30.0, 45.0, 60.0}) {
    const double altitude_m = 1.75 * f_px / body_px;
    int seen = 0, classified = 0;
    for (int k = 0; k < 8; ++k) {
      const detection::FramePair pair = render_pair(renderer, pal, k, altitude_m);
      const detection::FrameResult res = detector.process(pair);
      ASSERT_TRUE(res) << res.reason;
      for (const auto& a : world.distractors)
        for (const auto& c : res.candidates)
          if ((c.position_ned_m.head<2>() - a.position_ne_m).norm() < 1.0 && c.classification.ran) {
            ++seen;
            classified += c.classification.body();
            break;
          }
    }
    std::printf("animals at %.1f m: %d of %d candidate frames classified as bodies\n", altitude_m, classified, seen);
    EXPECT_GT(seen, 40);
    EXPECT_LE(classified, seen / 10) << body_px << " px";
  }
}

// Motion blur: the colour window is classified through the blur a shutter gives. A helicopter at
// 10 m/s with a 1/250 s shutter moves 4 cm, 1 px at 40 m; vibration of the camera platform adds
// 1-2 px (docs/world-format.md). Bodies 35 px long (40 m up with the PAL camera), the colour frame
// smeared along a line of each length in a direction that turns from frame to frame.
TEST(CascadeOnRendered, BodiesStayClassifiedThroughMotionBlur) {
  const auto video = sim::vtest_avi();
  if (!video) GTEST_SKIP() << "vtest.avi not found (Debian opencv-doc)";
  const sim::World world = body_world();
  const sim::Orthomosaic ortho(world, sim::recognisable_walkers(*video, detection::BodyClassifier::default_cascade_dir()));
  sim::Renderer renderer(ortho, world, {}, 7);
  const geo::Camera pal(geo::CameraIntrinsics::from_hfov(768, 576, geo::deg_to_rad(50.0)));
  const geo::LocalFrame frame(kOrigin);
  detection::Detector detector({pal, {}, pal, {}}, frame, geo::Plane::level(0.0), {});
  const double f_px = pal.intrinsics().fx_px, altitude_m = 1.75 * f_px / 35.0;
  std::map<double, double> share_by_blur_px;
  for (const double blur_px : {0.0, 1.0, 2.0, 3.0, 4.0, 6.0}) {
    BodyFrames n;
    for (int k = 0; k < 8; ++k) {
      const geo::CameraPose pose = nadir_pose(k, altitude_m);
      const double dir_rad = 0.7 * k;
      sim::Exposure exposure{pose};
      exposure.start.position_ned_m +=
          blur_px * altitude_m / f_px * Eigen::Vector3d(std::cos(dir_rad), std::sin(dir_rad), 0.0);
      const detection::FramePair pair{renderer.thermal(pal, pose), renderer.colour(pal, pose, &exposure),
                                      vehicle_at(k, altitude_m), kDown, 0.04 * k, {}};
      const detection::FrameResult res = detector.process(pair);
      ASSERT_TRUE(res) << res.reason;
      count_body_frames(res, world, [&](const Eigen::Vector3d& at) { return inside_pal(pal, pose, at); }, n);
    }
    share_by_blur_px[blur_px] = n.share();
    std::printf("colour blur %.0f px: %d fired, %d of %d body frames classified (%.2f)\n", blur_px, n.fired,
                n.classified, n.bodies, n.share());
    EXPECT_GT(n.bodies, 60);
  }
  // Measured 0.99, 0.92, 0.87, 0.78, 0.64, 0.12 (without the unsharp mask 0.95, 0.89, 0.78, 0.67,
  // 0.51, 0.08): the saliency map needs more than half of a body's frames.
  EXPECT_GE(share_by_blur_px[1.0], 0.85);
  EXPECT_GE(share_by_blur_px[2.0], 0.8);
  EXPECT_GE(share_by_blur_px[3.0], 0.7);
  EXPECT_GE(share_by_blur_px[4.0], 0.55);
}

// A DJI Matrice 30T-like pair (640 x 512 thermal of 61 deg diagonal, a 3840 x 2160 wide camera of
// 84 deg) at 60 m puts a body on 73 colour pixels, twice what the cascades were trained on: the
// window is area-averaged down to their scale, so 4K classifies as PAL does.
TEST(CascadeOnRendered, BodiesInFourKFramesAreClassifiedAsInPal) {
  const auto video = sim::vtest_avi();
  if (!video) GTEST_SKIP() << "vtest.avi not found (Debian opencv-doc)";
  const sim::World world = body_world();
  const sim::Orthomosaic ortho(world, sim::recognisable_walkers(*video, detection::BodyClassifier::default_cascade_dir()));
  const geo::LocalFrame frame(kOrigin);
  auto from_diagonal = [](int w, int h, double diagonal_deg) {
    const double f_px = 0.5 * std::hypot(w, h) / std::tan(geo::deg_to_rad(diagonal_deg) / 2);
    return geo::Camera(geo::CameraIntrinsics::from_hfov(w, h, 2 * std::atan(0.5 * w / f_px)));
  };
  struct Rig {
    const char* name;
    geo::Camera thermal, colour;
    double altitude_m;
  };
  const geo::Camera pal(geo::CameraIntrinsics::from_hfov(768, 576, geo::deg_to_rad(50.0)));
  for (const Rig& rig : {Rig{"PAL at 40 m", pal, pal, 40.0},
                         Rig{"M30T 4K at 60 m", from_diagonal(640, 512, 61.0), from_diagonal(3840, 2160, 84.0), 60.0}}) {
    sim::Renderer renderer(ortho, world, {}, 7);
    detection::Detector detector({rig.thermal, {}, rig.colour, {}}, frame, geo::Plane::level(0.0), {});
    BodyFrames n;
    for (int k = 0; k < 8; ++k) {
      const geo::CameraPose pose = nadir_pose(k, rig.altitude_m);
      const detection::FramePair pair{renderer.thermal(rig.thermal, pose), renderer.colour(rig.colour, pose),
                                      vehicle_at(k, rig.altitude_m), kDown, 0.04 * k, {}};
      const detection::FrameResult res = detector.process(pair);
      ASSERT_TRUE(res) << res.reason;
      count_body_frames(
          res, world,
          [&](const Eigen::Vector3d& at) {
            const auto t = geo::project_to_pixel(rig.thermal, pose, at);
            const auto c = geo::project_to_pixel(rig.colour, pose, at);
            return t && c && rig.thermal.in_image(*t) && rig.colour.in_image(*c);
          },
          n);
    }
    std::printf("%s: %d of %d body frames classified (%.2f)\n", rig.name, n.classified, n.bodies, n.share());
    EXPECT_GT(n.bodies, 60) << rig.name;
    EXPECT_GE(n.share(), 0.85) << rig.name;
  }
}

// In flight the thermal region's centre lies off the colour body's: its warm torso rather than the
// silhouette's middle, a smeared view, the two cameras' registration. A window centred 0.3 m off
// the body (6 px at 35 px per body) is still classified: the cascades' window has room to slide,
// and so has the HOG check (+-24 px of its 100 px body: 0.90 of them; with +-8 px 0.17, HOG
// rejecting 67 of 92).
TEST(CascadeOnRendered, AWindowCentredOffTheBodyIsStillClassified) {
  const auto video = sim::vtest_avi();
  if (!video) GTEST_SKIP() << "vtest.avi not found (Debian opencv-doc)";
  const sim::World world = body_world();
  const sim::Orthomosaic ortho(
      world, sim::recognisable_walkers(*video, detection::BodyClassifier::default_cascade_dir()));
  sim::Renderer renderer(ortho, world, {}, 7);
  const geo::Camera pal(geo::CameraIntrinsics::from_hfov(768, 576, geo::deg_to_rad(50.0)));
  detection::BodyClassifier classifier(detection::BodyClassifier::default_cascade_dir(), {});
  const double f_px = pal.intrinsics().fx_px, altitude_m = 1.75 * f_px / 35.0;
  for (const double off_m : {0.0, 0.3}) {
    int bodies = 0, classified = 0, hog_rejected = 0;
    for (int k = 0; k < 8; ++k) {
      const geo::CameraPose pose = nadir_pose(k, altitude_m);
      const cv::Mat colour = renderer.colour(pal, pose);
      for (std::size_t i = 0; i < world.bodies.size(); ++i) {
        const sim::Body& b = world.bodies[i];
        const Eigen::Vector3d at(b.position_ne_m.x(), b.position_ne_m.y(), 0.0);
        if (!inside_pal(pal, pose, at)) continue;
        const double h = geo::deg_to_rad(b.heading_deg), turn = 2.4 * static_cast<double>(i + 3 * k);
        const Eigen::Vector3d head = at + Eigen::Vector3d(std::cos(h), std::sin(h), 0.0);
        const Eigen::Vector3d off = at + off_m * Eigen::Vector3d(std::cos(turn), std::sin(turn), 0.0);
        const auto c = geo::project_to_pixel(pal, pose, off), a = geo::project_to_pixel(pal, pose, at),
                   t = geo::project_to_pixel(pal, pose, head);
        ASSERT_TRUE(c && a && t);
        const double axis_rad = std::atan2(t->y() - a->y(), t->x() - a->x());
        const detection::Classification r =
            classifier.classify(colour, *c, 1.8 * f_px / altitude_m, axis_rad);
        ++bodies;
        classified += r.body();
        hog_rejected += r.hog_rejected;
      }
    }
    const double share = static_cast<double>(classified) / std::max(1, bodies);
    std::printf("window %.1f m off the body: %d of %d classified (%.2f), %d rejected by HOG\n", off_m,
                classified, bodies, share, hog_rejected);
    EXPECT_GT(bodies, 60);
    EXPECT_GE(share, 0.85) << off_m << " m off";
  }
}

// The thermal region of a body that fits is regrown at higher levels into its core (thermal.
// max_grow_fraction 0.8, for a body on a warm road; off by default, docs/detection-config.md): in a
// still frame the core costs the colour check no look. Persons (34 C) and dummies (29 C) on grass, realistic
// frames, PAL at 35 and 45 m, both ways.
TEST(CascadeOnRendered, ABodysCoreLooksWhereTheWholeRegionLooks) {
  const auto video = sim::vtest_avi();
  if (!video) GTEST_SKIP() << "vtest.avi not found (Debian opencv-doc)";
  const geo::LocalFrame frame(kOrigin);
  nlohmann::json bodies = nlohmann::json::array();
  for (int i = 0; i < 12; ++i) {
    const geo::Geodetic g = frame.to_geodetic({7.0 * (i / 4) - 7.0, 7.0 * (i % 4) - 10.5, 0.0});
    bodies.push_back({{"lat", g.lat_deg},
                      {"lon", g.lon_deg},
                      {"heading_deg", 30 * i},
                      {"kind", i % 2 ? "dummy" : "person"}});
  }
  const sim::World world = sim::parse_world(
      {{"origin", {{"lat", kOrigin.lat_deg}, {"lon", kOrigin.lon_deg}, {"alt_m", kOrigin.alt_m}}},
       {"bodies", bodies}},
      "core world");
  const sim::Orthomosaic ortho(
      world, sim::recognisable_walkers(*video, detection::BodyClassifier::default_cascade_dir()));
  sim::Renderer renderer(ortho, world, {}, 7);
  const geo::Camera pal(geo::CameraIntrinsics::from_hfov(768, 576, geo::deg_to_rad(50.0)));
  std::map<double, std::map<std::string, BodyFrames>> by_level;
  for (const double max_grow : {0.0, 0.8}) {
    detection::DetectorConfig config;
    config.thermal.max_grow_fraction = max_grow;
    detection::Detector detector({pal, {}, pal, {}}, frame, geo::Plane::level(0.0), config);
    for (int k = 0; k < 16; ++k) {
      const double altitude_m = k < 8 ? 35.0 : 45.0;
      const geo::CameraPose pose = nadir_pose(k % 8, altitude_m);
      const detection::FramePair pair = render_pair(renderer, pal, k % 8, altitude_m);
      const detection::FrameResult res = detector.process(pair);
      ASSERT_TRUE(res) << res.reason;
      for (const char* kind : {"person", "dummy"}) {
        sim::World of_kind = world;
        std::erase_if(of_kind.bodies, [&](const sim::Body& b) {
          return (b.kind == sim::BodyKind::Dummy) != (std::string(kind) == "dummy");
        });
        count_body_frames(
            res, of_kind, [&](const Eigen::Vector3d& at) { return inside_pal(pal, pose, at); },
            by_level[max_grow][kind]);
      }
    }
    for (const auto& [kind, n] : by_level[max_grow])
      std::printf("max_grow_fraction %.1f, %s: %d of %d body frames classified (%.2f)\n", max_grow,
                  kind.c_str(), n.classified, n.bodies, n.share());
  }
  for (const char* kind : {"person", "dummy"}) {
    const BodyFrames whole = by_level[0.0][kind], core = by_level[0.8][kind];
    EXPECT_GT(whole.bodies, 40) << kind;
    EXPECT_GE(core.share(), whole.share() - 0.05) << kind;
    EXPECT_GE(core.share(), 0.75) << kind;
  }
}
