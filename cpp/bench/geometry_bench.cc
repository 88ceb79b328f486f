// Pose operations per second, beside a reference measured in the same run: one Eigen
// Matrix4d * Matrix4d product (the cost of composing two homogeneous transforms). Each
// benchmark sweeps the same 1024 seeded random inputs per iteration, so figures are per item;
// the table at the end prints each operation's time in units of the reference.
#include <benchmark/benchmark.h>

#include <cstdio>
#include <map>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include "bench_cpu.h"
#include "rarbot/geometry.h"

namespace rarbot {
namespace {

constexpr int kBatch = 1024;
constexpr const char* kReference = "BM_Matrix4dProduct";

struct Inputs {
  std::vector<Pose4> poses_a, poses_b;
  std::vector<Vec6> twists;
  std::vector<SE3> transforms;
  std::vector<Eigen::Matrix4d> matrices_a, matrices_b;

  Inputs() {
    std::mt19937_64 rng(7);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    for (int i = 0; i < kBatch; ++i) {
      poses_a.push_back({u(rng), u(rng), u(rng), std::numbers::pi * u(rng)});
      poses_b.push_back({u(rng), u(rng), u(rng), std::numbers::pi * u(rng)});
      Vec6 xi;
      xi << u(rng), u(rng), u(rng), 1.5 * u(rng), 1.5 * u(rng), 1.5 * u(rng);
      twists.push_back(xi);
      transforms.push_back(ExpSE3(xi));
      matrices_a.push_back(ExpSE3(xi).matrix());
      matrices_b.push_back(EndEffectorToSE3(poses_b.back()).matrix());
    }
  }
};

const Inputs& Data() {
  static const Inputs inputs;
  return inputs;
}

void BM_Matrix4dProduct(benchmark::State& state) {
  const Inputs& in = Data();
  for (auto _ : state) {
    for (int i = 0; i < kBatch; ++i) {
      Eigen::Matrix4d c = in.matrices_a[i] * in.matrices_b[i];
      benchmark::DoNotOptimize(c);
    }
  }
  state.SetItemsProcessed(state.iterations() * kBatch);
}
BENCHMARK(BM_Matrix4dProduct);

void BM_DisplacementInEndEffector(benchmark::State& state) {
  const Inputs& in = Data();
  for (auto _ : state) {
    for (int i = 0; i < kBatch; ++i) {
      Pose4 d = DisplacementInEndEffector(in.poses_a[i], in.poses_b[i]);
      benchmark::DoNotOptimize(d);
    }
  }
  state.SetItemsProcessed(state.iterations() * kBatch);
}
BENCHMARK(BM_DisplacementInEndEffector);

void BM_ApplyDisplacement(benchmark::State& state) {
  const Inputs& in = Data();
  for (auto _ : state) {
    for (int i = 0; i < kBatch; ++i) {
      Pose4 b = ApplyDisplacement(in.poses_a[i], in.poses_b[i]);
      benchmark::DoNotOptimize(b);
    }
  }
  state.SetItemsProcessed(state.iterations() * kBatch);
}
BENCHMARK(BM_ApplyDisplacement);

void BM_EndEffectorToSE3(benchmark::State& state) {
  const Inputs& in = Data();
  for (auto _ : state) {
    for (int i = 0; i < kBatch; ++i) {
      SE3 T = EndEffectorToSE3(in.poses_a[i]);
      benchmark::DoNotOptimize(T);
    }
  }
  state.SetItemsProcessed(state.iterations() * kBatch);
}
BENCHMARK(BM_EndEffectorToSE3);

void BM_ExpSE3(benchmark::State& state) {
  const Inputs& in = Data();
  for (auto _ : state) {
    for (int i = 0; i < kBatch; ++i) {
      SE3 T = ExpSE3(in.twists[i]);
      benchmark::DoNotOptimize(T);
    }
  }
  state.SetItemsProcessed(state.iterations() * kBatch);
}
BENCHMARK(BM_ExpSE3);

void BM_LogSE3(benchmark::State& state) {
  const Inputs& in = Data();
  for (auto _ : state) {
    for (int i = 0; i < kBatch; ++i) {
      Vec6 xi = LogSE3(in.transforms[i]);
      benchmark::DoNotOptimize(xi);
    }
  }
  state.SetItemsProcessed(state.iterations() * kBatch);
}
BENCHMARK(BM_LogSE3);

void BM_IntegrateTwist(benchmark::State& state) {
  const Inputs& in = Data();
  for (auto _ : state) {
    for (int i = 0; i < kBatch; ++i) {
      SE3 T = IntegrateTwist(in.transforms[i], Twist::FromVector(in.twists[i]), 0.01);
      benchmark::DoNotOptimize(T);
    }
  }
  state.SetItemsProcessed(state.iterations() * kBatch);
}
BENCHMARK(BM_IntegrateTwist);

// Console output as usual, plus the per-item times kept for the ratio table.
class RatioReporter : public benchmark::ConsoleReporter {
 public:
  void ReportRuns(const std::vector<Run>& runs) override {
    for (const Run& run : runs) {
      if (run.run_type == Run::RT_Iteration && run.iterations > 0) {
        ns_per_item_[run.benchmark_name()] = run.GetAdjustedCPUTime() * 1e9 /
                                             benchmark::GetTimeUnitMultiplier(run.time_unit) /
                                             kBatch;
      }
    }
    ConsoleReporter::ReportRuns(runs);
  }
  void PrintRatios() const {
    const auto ref = ns_per_item_.find(kReference);
    if (ref == ns_per_item_.end()) return;
    std::printf("\non %s:\n%-32s %12s %14s %16s\n", bench::CpuModelName().c_str(),
                "operation (CPU time)", "ns/op", "Mops/s", "x Matrix4d product");
    for (const auto& [name, ns] : ns_per_item_) {
      std::printf("%-32s %12.2f %14.1f %16.2f\n", name.c_str(), ns, 1e3 / ns, ns / ref->second);
    }
  }

 private:
  std::map<std::string, double> ns_per_item_;
};

}  // namespace
}  // namespace rarbot

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  rarbot::bench::AddCpuModelContext();
  rarbot::RatioReporter reporter;
  benchmark::RunSpecifiedBenchmarks(&reporter);
  reporter.PrintRatios();
  benchmark::Shutdown();
  return 0;
}
