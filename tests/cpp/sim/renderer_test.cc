// Renderer: headless EGL / OSMesa, RGB not constant, metric depth, determinism, back-ends agree.
#include "rarbot/sim/renderer.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <set>
#include <thread>

#include "sim_test_objects.h"
#include "test_support.h"

namespace rarbot::sim {
namespace {

using ::testing::HasSubstr;

TEST(Renderer, ParsesBackEndNames) {
  EXPECT_EQ(ParseGlBackend("EGL"), GlBackend::kEgl);
  EXPECT_EQ(ParseGlBackend("osmesa"), GlBackend::kOsmesa);
  try {
    ParseGlBackend("glx");
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(e.what(), HasSubstr("'egl' or 'osmesa'"));
  }
  setenv("RARBOT_GL", "nope", 1);
  EXPECT_THROW(DefaultGlBackend(), std::invalid_argument);
  setenv("RARBOT_GL", "osmesa", 1);
  EXPECT_EQ(DefaultGlBackend(), GlBackend::kOsmesa);
  unsetenv("RARBOT_GL");
  EXPECT_EQ(DefaultGlBackend(), GlBackend::kEgl);
}

TEST(Renderer, TableFrameIsNotConstant) {
  World world(testing::TestBox());
  world.Reset(0);
  Renderer renderer(world, GlBackend::kEgl);
  const RgbdImage im = renderer.RenderWrist(world);
  ASSERT_EQ(im.height, 128);
  ASSERT_EQ(im.width, 128);
  ASSERT_EQ(im.rgb.size(), 128u * 128 * 3);
  std::set<int> values(im.rgb.begin(), im.rgb.end());
  EXPECT_GT(values.size(), 20u);
  const auto [lo, hi] = std::minmax_element(im.depth.begin(), im.depth.end());
  EXPECT_GT(*hi - *lo, 0.05f);  // the box stands out of the table
}

// From the start pose the camera looks straight down from 0.70 m: every table pixel is at
// depth 0.70 m along the optical axis, every floor pixel at 0.70 + 0.75 m.
TEST(Renderer, DepthIsMetricPerPixel) {
  World world(testing::EmptyScene());
  world.Reset(0);
  Renderer renderer(world, GlBackend::kEgl);
  const RgbdImage im = renderer.RenderWrist(world);
  const SE3 T_WC =
      world.CameraPose(kWristCamera);  // MuJoCo camera frame: x right, y up, looks along -z
  EXPECT_NEAR(T_WC.translation().z() - world.table_height(), 0.70, 2e-3);
  EXPECT_NEAR(T_WC.translation().head<2>().norm(), 0.0, 2e-3);  // over the table centre
  const double f = 0.5 * im.height / std::tan(world.config().wrist_camera.fovy_deg * M_PI / 360.0);
  int table_pixels = 0, floor_pixels = 0;
  double worst = 0;
  for (int r = 0; r < im.height; ++r) {
    for (int c = 0; c < im.width; ++c) {
      // Ray through the pixel centre (row 0 at the top), unit length along the optical axis.
      const Vec3 ray_e((c + 0.5 - im.width / 2.0) / f, -(r + 0.5 - im.height / 2.0) / f, -1.0);
      const Vec3 ray_w = T_WC.linear() * ray_e;
      const Vec3 o = T_WC.translation();
      const double t_table = (world.table_height() - o.z()) / ray_w.z();
      const Vec3 hit = o + t_table * ray_w;
      const double margin = 0.01;  // skip the pixels on the table edge (partly table, partly floor)
      double expected;
      if (std::abs(hit.x()) < world.table_half_x() - margin &&
          std::abs(hit.y()) < world.table_half_y() - margin) {
        expected = t_table;  // depth along the optical axis (ray_e.z == 1)
        ++table_pixels;
      } else if (std::abs(hit.x()) > world.table_half_x() + margin ||
                 std::abs(hit.y()) > world.table_half_y() + margin) {
        expected = (world.table_height() - 0.75 - o.z()) / ray_w.z();
        ++floor_pixels;
      } else {
        continue;
      }
      const double err = std::abs(im.depth[r * im.width + c] - expected);
      worst = std::max(worst, err);
    }
  }
  EXPECT_GT(table_pixels, 128 * 128 / 2);
  EXPECT_GT(floor_pixels, 100);
  EXPECT_LT(worst, 5e-3) << "worst per-pixel depth error (m)";
  // The centre pixel: 0.70 m.
  EXPECT_NEAR(im.depth[64 * 128 + 64], 0.70, 5e-3);
}

TEST(Renderer, SameSeedGivesSameFirstObservationBytes) {
  World a(testing::TestBox()), b(testing::TestBox());
  a.Reset(7);
  b.Reset(7);
  Renderer ra(a, GlBackend::kEgl), rb(b, GlBackend::kEgl);
  const RgbdImage ia = ra.RenderWrist(a), ib = rb.RenderWrist(b);
  EXPECT_EQ(ia.rgb, ib.rgb);
  EXPECT_EQ(ia.depth, ib.depth);
  a.Reset(8);
  EXPECT_NE(ra.RenderWrist(a).rgb, ia.rgb);
}

// Renders one wrist frame with DefaultGlBackend() into $RARBOT_RENDER_DUMP (rgb bytes then
// float depths). A helper, not a test: EglAndOsmesaAgree runs it in child processes (MuJoCo's GL
// function table is process-wide: one back-end per process), so it is DISABLED_ for ctest.
TEST(Renderer, DISABLED_DumpFrameForBackendComparison) {
  const char* dump = std::getenv("RARBOT_RENDER_DUMP");
  ASSERT_NE(dump, nullptr) << "RARBOT_RENDER_DUMP names the output file";
  World world(testing::TestBox());
  world.Reset(5);
  RgbdImage im;
  try {
    Renderer r(world);
    im = r.RenderWrist(world);
  } catch (const std::runtime_error& e) {
    std::ofstream(std::string(dump) + ".err") << e.what();
    throw;
  }
  std::ofstream out(dump, std::ios::binary);
  out.write(reinterpret_cast<const char*>(im.rgb.data()),
            static_cast<std::streamsize>(im.rgb.size()));
  out.write(reinterpret_cast<const char*>(im.depth.data()),
            static_cast<std::streamsize>(im.depth.size() * sizeof(float)));
  ASSERT_TRUE(out.good());
}

RgbdImage FrameFromChild(const std::string& backend, const std::filesystem::path& file) {
  const std::string self = std::filesystem::read_symlink("/proc/self/exe").string();
  const std::string cmd =
      "RARBOT_GL=" + backend + " RARBOT_RENDER_DUMP=" + file.string() + " '" + self +
      "' --gtest_also_run_disabled_tests"
      " --gtest_filter=Renderer.DISABLED_DumpFrameForBackendComparison > /dev/null 2>&1";
  if (rarbot::testing::RunCommand(cmd) != 0) {
    std::ifstream err(file.string() + ".err");
    std::string message((std::istreambuf_iterator<char>(err)), std::istreambuf_iterator<char>());
    throw std::runtime_error(message.empty() ? "child failed: " + cmd : message);
  }
  RgbdImage im(128, 128);
  std::ifstream in(file, std::ios::binary);
  in.read(reinterpret_cast<char*>(im.rgb.data()), static_cast<std::streamsize>(im.rgb.size()));
  in.read(reinterpret_cast<char*>(im.depth.data()),
          static_cast<std::streamsize>(im.depth.size() * sizeof(float)));
  EXPECT_TRUE(in.good()) << "no frame from the " << backend << " child";
  return im;
}

TEST(Renderer, EglAndOsmesaAgree) {
  rarbot::testing::TempDir dir;
  const RgbdImage egl = FrameFromChild("egl", dir.path() / "egl.bin");
  RgbdImage osmesa;
  try {
    osmesa = FrameFromChild("osmesa", dir.path() / "osmesa.bin");
  } catch (const std::runtime_error& e) {
    // Only a machine without libOSMesa may skip; anything else fails (the renderer loads the
    // back-end libraries itself so that MuJoCo 2.2.2 takes OSMesa's GL entry points).
    const std::string what = e.what();
    if (what.find("cannot load the library") != std::string::npos)
      GTEST_SKIP() << "libOSMesa is not installed: " << what;
    FAIL() << what;
  }
  std::set<int> values(osmesa.rgb.begin(), osmesa.rgb.end());
  EXPECT_GT(values.size(), 20u) << "the OSMesa frame is blank";
  int differing = 0, max_diff = 0;
  for (size_t i = 0; i < egl.rgb.size(); ++i) {
    const int d = std::abs(int(egl.rgb[i]) - int(osmesa.rgb[i]));
    differing += d > 2;
    max_diff = std::max(max_diff, d);
  }
  EXPECT_LT(differing, static_cast<int>(egl.rgb.size() / 100))
      << "max channel difference " << max_diff;
  float depth_diff = 0;
  for (size_t i = 0; i < egl.depth.size(); ++i)
    depth_diff = std::max(depth_diff, std::abs(egl.depth[i] - osmesa.depth[i]));
  EXPECT_LT(depth_diff, 1e-3f);
}

TEST(Renderer, SecondBackEndInOneProcessFailsClearly) {
  World world(testing::TestBox());
  Renderer first(world, GlBackend::kEgl);
  try {
    Renderer second(world, GlBackend::kOsmesa);
    FAIL() << "expected an error";
  } catch (const std::runtime_error& e) {
    EXPECT_THAT(e.what(), HasSubstr("one back-end per process"));
    EXPECT_THAT(e.what(), HasSubstr("RARBOT_GL"));
  }
}

TEST(Renderer, ThirdPersonAndCustomSizes) {
  World world(testing::TestBox());
  world.Reset(0);
  Renderer renderer(world, GlBackend::kEgl);
  const RgbdImage third = renderer.RenderThirdPerson(world);
  EXPECT_EQ(third.height, 240);
  EXPECT_EQ(third.width, 320);
  std::set<int> values(third.rgb.begin(), third.rgb.end());
  EXPECT_GT(values.size(), 20u);
  EXPECT_THROW(renderer.Render(world, kWristCamera, 1000, 1000), std::invalid_argument);
  EXPECT_THROW(renderer.Render(world, "nope", 64, 64), std::out_of_range);
  World other(testing::EmptyScene());
  EXPECT_THROW(renderer.RenderWrist(other), std::logic_error);
}

}  // namespace
}  // namespace rarbot::sim

namespace rarbot::sim {
namespace {

// A control loop in a worker thread renders with a Renderer made on the main thread.
TEST(Renderer, UsableFromAnotherThread) {
  World world(testing::TestBox());
  world.Reset(2);
  Renderer renderer(world, GlBackend::kEgl);
  const RgbdImage here = renderer.RenderWrist(world);
  RgbdImage there;
  std::thread worker([&] { there = renderer.RenderWrist(world); });
  worker.join();
  EXPECT_EQ(here.rgb, there.rgb);
  EXPECT_EQ(here.depth, there.depth);
}

}  // namespace
}  // namespace rarbot::sim
