// Simulator throughput: 128x128 RGB-D frames/s (wrist camera, including kinematics and scene
// update) and physics steps/s (dt 0.002), each for an object scene beside the EMPTY scene
// (table, floor, gripper) on the same GL context in the same run; the ratio is printed last.
// Pour scenes (a held cup with 20 free particles: the costliest physics) are measured per
// catalog pour object after reset, and as a full scripted pour demonstration, each beside a
// grasp scene (can_train_0) measured in the same run. Figures only, never asserted. Back-end:
// RARBOT_GL (egl default).
#include <benchmark/benchmark.h>

#include <cstdio>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "bench_cpu.h"
#include "rarbot/sim/catalog.h"
#include "rarbot/sim/demonstrator.h"
#include "rarbot/sim/renderer.h"
#include "rarbot/sim/sim_robot.h"
#include "rarbot/sim/world.h"

namespace {

using rarbot::RgbdImage;
using rarbot::sim::ObjectSpec;
using rarbot::sim::Renderer;
using rarbot::sim::World;

// A can (the grasp experiments' object) and a held 4 cm cube: contacts in the scene.
ObjectSpec ObjectScene() {
  ObjectSpec s;
  s.name = "bench_can";
  s.mjcf_body =
      "<geom name=\"object_geom\" type=\"cylinder\" size=\"0.03 0.06\" pos=\"0 0 0.06\" "
      "mass=\"0.35\" "
      "rgba=\"0.2 0.4 0.8 1\"/><geom name=\"object_lid\" type=\"cylinder\" size=\"0.032 0.005\" "
      "pos=\"0 0 0.125\" "
      "rgba=\"0.8 0.8 0.8 1\"/>";
  s.held_body =
      "<geom name=\"held_geom\" type=\"box\" size=\"0.02 0.02 0.02\" mass=\"0.08\" rgba=\"0.9 0.8 "
      "0.2 1\"/>";
  s.held_in_gripper = {0.0, 0.0, -0.03, 0.0};
  return s;
}
ObjectSpec EmptyScene() {
  ObjectSpec s;
  s.name = "empty";
  return s;
}

void RenderRgbd(benchmark::State& state, bool with_object) {
  World world(with_object ? ObjectScene() : EmptyScene());
  world.Reset(0);
  Renderer renderer(world);
  RgbdImage image(128, 128);
  const int cam = world.CameraId(rarbot::sim::kWristCamera);
  renderer.RenderInto(world, cam, image);  // warm-up
  int64_t frames = 0;
  for (auto _ : state) {
    renderer.RenderInto(world, cam, image);
    benchmark::DoNotOptimize(image.depth.data());
    ++frames;
  }
  state.SetItemsProcessed(frames);
  state.SetLabel(std::string(rarbot::sim::GlBackendName(renderer.backend())) + " 128x128 RGB-D");
}

void PhysicsSteps(benchmark::State& state, bool with_object) {
  World world(with_object ? ObjectScene() : EmptyScene());
  world.Reset(0);
  int64_t steps = 0;
  for (auto _ : state) {
    world.Step(100);
    steps += 100;
  }
  state.SetItemsProcessed(steps);
  state.SetLabel(with_object ? "can + held cube, dt 0.002" : "empty scene, dt 0.002");
}

// Physics steps/s of a catalog object's scene after reset (a pour scene: the particles rest in
// the held cup, the costliest state of the episode's first seconds).
void CatalogPhysicsSteps(benchmark::State& state, const std::string& name) {
  World world(rarbot::sim::Catalog::Procedural(0).Get(name));
  world.Reset(1);
  int64_t steps = 0;
  for (auto _ : state) {
    world.Step(50);
    steps += 50;
  }
  state.SetItemsProcessed(steps);
  state.SetLabel(name + " after reset, dt 0.002");
}

// One full scripted demonstration (reset, move to b^W, the expert's plan, 0.5 s settle) per
// iteration; items = simulated milliseconds, so items/s = simulated ms per CPU second.
void CatalogDemonstration(benchmark::State& state, const std::string& name) {
  auto world = std::make_shared<World>(rarbot::sim::Catalog::Procedural(0).Get(name));
  rarbot::sim::SimRobotConfig rc;
  rc.gripper_timeout = 0;
  rarbot::sim::SimRobot robot(world, nullptr, rc);
  double simulated = 0;
  int ok = 0, n = 0;
  for (auto _ : state) {
    world->Reset(static_cast<std::uint64_t>(n));
    const double t0 = world->time();
    const rarbot::sim::RecordedDemo d = rarbot::sim::RecordDemonstration(robot);
    simulated += world->time() - t0;
    ok += d.result.status.success;
    ++n;
  }
  state.SetItemsProcessed(static_cast<int64_t>(simulated * 1000));  // simulated ms
  state.counters["success"] = n > 0 ? static_cast<double>(ok) / n : 0.0;
  state.SetLabel(name + " scripted demonstration");
}

// Every pour object of the catalog (they all carry the particle cup) and the grasp reference.
std::vector<std::string> PourObjects() {
  std::vector<std::string> names;
  const rarbot::sim::Catalog catalog = rarbot::sim::Catalog::Procedural(0);
  for (const ObjectSpec& o : catalog.objects())
    if (o.task == "pour") names.push_back(o.name);
  return names;
}
constexpr const char* kGraspReference = "can_train_0";

// These run on CPU time (single-threaded physics): on the shared 2-core machines wall time
// swings with the other jobs' load, CPU time much less.
void RegisterCatalogBenchmarks() {
  benchmark::RegisterBenchmark("BM_PhysicsStep_Grasp/can_train_0", CatalogPhysicsSteps,
                               std::string(kGraspReference))
      ->MinTime(0.3)
      ->Unit(benchmark::kMicrosecond);
  for (const std::string& name : PourObjects())
    benchmark::RegisterBenchmark(("BM_PhysicsStep_Pour/" + name).c_str(), CatalogPhysicsSteps, name)
        ->MinTime(0.3)
        ->Unit(benchmark::kMicrosecond);
  benchmark::RegisterBenchmark("BM_Demonstration_Grasp/can_train_0", CatalogDemonstration,
                               std::string(kGraspReference))
      ->Iterations(3)
      ->Unit(benchmark::kMillisecond);
  for (const char* name : {"mug_train_0", "bowl_train_0", "pan_train_0"})
    benchmark::RegisterBenchmark((std::string("BM_Demonstration_Pour/") + name).c_str(),
                                 CatalogDemonstration, std::string(name))
        ->Iterations(3)
        ->Unit(benchmark::kMillisecond);
}

void BM_RenderRgbd_Empty(benchmark::State& s) { RenderRgbd(s, false); }
void BM_RenderRgbd_Object(benchmark::State& s) { RenderRgbd(s, true); }
void BM_PhysicsStep_Empty(benchmark::State& s) { PhysicsSteps(s, false); }
void BM_PhysicsStep_Object(benchmark::State& s) { PhysicsSteps(s, true); }

BENCHMARK(BM_RenderRgbd_Empty)->UseRealTime()->MinTime(1.0)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_RenderRgbd_Object)->UseRealTime()->MinTime(1.0)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_PhysicsStep_Empty)->UseRealTime()->MinTime(1.0)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_PhysicsStep_Object)->UseRealTime()->MinTime(1.0)->Unit(benchmark::kMicrosecond);

}  // namespace

int main(int argc, char** argv) {
  RegisterCatalogBenchmarks();
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  rarbot::bench::AddCpuModelContext();
  // Collects each benchmark's items/s (real time) while printing as usual.
  class RateReporter : public benchmark::ConsoleReporter {
   public:
    void ReportRuns(const std::vector<Run>& runs) override {
      for (const Run& run : runs) {
        if (run.run_type != Run::RT_Iteration || run.error_occurred) continue;
        auto it = run.counters.find("items_per_second");
        if (it != run.counters.end()) rates_[run.benchmark_name()] = it->second.value;
      }
      ConsoleReporter::ReportRuns(runs);
    }
    std::map<std::string, double> rates_;
  } reporter;
  benchmark::RunSpecifiedBenchmarks(&reporter);
  auto rate = [&](const std::string& prefix) {
    for (const auto& [name, value] : reporter.rates_)
      if (name.rfind(prefix, 0) == 0) return value;
    return 0.0;
  };
  const double re = rate("BM_RenderRgbd_Empty"), ro = rate("BM_RenderRgbd_Object");
  const double pe = rate("BM_PhysicsStep_Empty"), po = rate("BM_PhysicsStep_Object");
  std::printf("\nsim_bench summary (same process, same GL context), on %s\n",
              rarbot::bench::CpuModelName().c_str());
  if (re > 0 && ro > 0)
    std::printf(
        "  RGB-D 128x128 frames/s: object %.0f, empty %.0f, ratio object/empty %.2f (goal >= "
        "500)\n",
        ro, re, ro / re);
  if (pe > 0 && po > 0)
    std::printf("  physics steps/s (dt 0.002): object %.0f, empty %.0f, ratio object/empty %.2f\n",
                po, pe, po / pe);
  const double grasp = rate("BM_PhysicsStep_Grasp/");
  for (const std::string& name : PourObjects()) {
    const double pour = rate("BM_PhysicsStep_Pour/" + name);
    if (pour > 0 && grasp > 0)
      std::printf("  physics steps/s after reset: %-16s %7.0f, grasp %s %7.0f, ratio %.3f\n",
                  name.c_str(), pour, kGraspReference, grasp, pour / grasp);
  }
  const double demo_grasp = rate("BM_Demonstration_Grasp/");
  for (const char* name : {"mug_train_0", "bowl_train_0", "pan_train_0"}) {
    const double demo = rate(std::string("BM_Demonstration_Pour/") + name);
    // items are simulated milliseconds: CPU s per simulated s = 1000 / rate.
    if (demo > 0 && demo_grasp > 0)
      std::printf(
          "  scripted demonstration, CPU s per simulated s: %-13s %.3f, grasp %s %.3f, ratio "
          "%.1f\n",
          name, 1000 / demo, kGraspReference, 1000 / demo_grasp, demo_grasp / demo);
  }
  benchmark::Shutdown();
  return 0;
}
