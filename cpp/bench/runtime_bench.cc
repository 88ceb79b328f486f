// Runtime benchmarks. Figures, never assertions; each beside a reference from the same run:
//  - Retrieve/N: exact cosine retrieval over N x 256 features vs the memory-bandwidth bound: a
//    read-only pass (an XOR of every word) over the same feature bytes the search scans, in the
//    same run. A search reads each byte once and writes N scores, so it can be no faster.
//  - RetrieveApproximate/rows/kind: FAISS HNSW and IVF (kind 1, 2) vs the exact index (kind 0)
//    at 10^4, 10^5, 10^6 x 256: query time, recall@1 against the exact top-1, build time.
//  - ServoStep: one servo iteration of the real ServoLoop (observe, encode, retrieve, align,
//    command), its split into encode / retrieve / align / command ms, and heap allocations per
//    step MEASURED by counting every global operator new in this binary, split by phase.
//    The label names what each network ran ("encoder:aoti,align:torchscript": a manifest's
//    AOTInductor backend, or the TorchScript artefact).
//    With --models DIR (DIR/encoder, DIR/align: TorchScript exports, e.g. written by
//    python -m rarbot.bench.runtime_bench), or --encoder-model DIR --align-model DIR (what
//    make demo writes: out/demo/models/enc_<encoder>, out/demo/models/align), the LibTorch models
//    run; otherwise analytic ones.
// The CPU model is in the context header and in the summaries.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <atomic>
#include <bit>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <memory>
#include <new>
#include <random>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "bench_cpu.h"
#include "rarbot/models/alignment_model.h"
#include "rarbot/models/encoder_model.h"
#include "rarbot/runtime/adapters.h"
#include "rarbot/runtime/faiss_index.h"
#include "rarbot/runtime/feature_index.h"
#include "rarbot/runtime/servo_loop.h"

// ---- allocation counting: every global operator new of the process (LibTorch's included) ----
// GCC pairs the replaced operators with malloc/free and then flags its own inlined pairing
// (new -> free) as mismatched; here the pairing is the definition of the replacement.
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
namespace {
std::atomic<long long> g_news{0};
}  // namespace
void* operator new(std::size_t n) {
  g_news.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n) { return ::operator new(n); }
void* operator new(std::size_t n, const std::nothrow_t&) noexcept {
  g_news.fetch_add(1, std::memory_order_relaxed);
  return std::malloc(n ? n : 1);
}
void* operator new[](std::size_t n, const std::nothrow_t& t) noexcept {
  return ::operator new(n, t);
}
void* operator new(std::size_t n, std::align_val_t a) {
  g_news.fetch_add(1, std::memory_order_relaxed);
  void* p = nullptr;
  if (posix_memalign(&p, std::max(sizeof(void*), static_cast<std::size_t>(a)), n ? n : 1) != 0)
    throw std::bad_alloc();
  return p;
}
void* operator new[](std::size_t n, std::align_val_t a) { return ::operator new(n, a); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
void operator delete(void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }

namespace {

using namespace rarbot;
using namespace rarbot::runtime;
using Clock = std::chrono::steady_clock;

std::string g_encoder_dir, g_align_dir;  // TorchScript model directories (empty: analytic)
int g_threads = 1;                       // --threads: the models' intra-op threads
constexpr int kImage = 128;

RowMajorMatrixXf RandomFeatures(Eigen::Index n, Eigen::Index d) {
  std::mt19937 gen(1);
  std::normal_distribution<float> g;
  RowMajorMatrixXf f(n, d);
  for (Eigen::Index i = 0; i < f.size(); ++i) f.data()[i] = g(gen);
  return f;
}

// ---- retrieval vs the bandwidth bound ----
// A read-only pass: every float's bits XOR-ed together, in 16 independent lanes. Integer XOR is
// associative, so the compiler vectorises it (a float sum it may not reorder), and the lanes
// keep several loads in flight: measured faster than Eigen's matrix-vector product over the
// same bytes, in cache and out of it, so it bounds the search from below.
std::uint32_t ReadPass(const float* data, Eigen::Index n) {
  std::uint32_t lanes[16] = {};
  Eigen::Index i = 0;
  for (; i + 16 <= n; i += 16)
    for (int k = 0; k < 16; ++k) lanes[k] ^= std::bit_cast<std::uint32_t>(data[i + k]);
  std::uint32_t acc = 0;
  for (; i < n; ++i) acc ^= std::bit_cast<std::uint32_t>(data[i]);
  for (const std::uint32_t lane : lanes) acc ^= lane;
  return acc;
}

std::map<Eigen::Index, std::pair<double, double>> g_retrieve_results;  // rows -> (search, read) us

void PrintRetrieveSummary() {
  if (g_retrieve_results.empty()) return;
  std::printf(
      "\nexact retrieval over N x 256 features on %s, beside a read-only pass over the "
      "same bytes:\n%9s %12s %14s %14s\n",
      rarbot::bench::CpuModelName().c_str(), "rows", "search_us", "read_pass_us", "x read pass");
  for (const auto& [n, r] : g_retrieve_results)
    std::printf("%9lld %12.1f %14.1f %14.2f\n", static_cast<long long>(n), r.first, r.second,
                r.first / r.second);
}

void BM_Retrieve(benchmark::State& state) {
  const Eigen::Index n = state.range(0), d = 256;
  ExactCosineIndex index(RandomFeatures(n, d), std::vector<int>(static_cast<std::size_t>(n), 0));
  std::vector<float> q(static_cast<std::size_t>(d), 0.1f);
  q[3] = 1.0f;
  std::vector<SearchHit> hits(1);
  // Same-run reference: a read-only pass over the index's own feature bytes (what a search
  // scans), best of 5 after one warm-up pass.
  const std::size_t bytes = index.BytesScanned();
  double best_read = 1e30;
  for (int r = 0; r < 6; ++r) {
    const auto t0 = Clock::now();
    benchmark::DoNotOptimize(ReadPass(index.features().data(), index.features().size()));
    if (r > 0)
      best_read = std::min(best_read, std::chrono::duration<double>(Clock::now() - t0).count());
  }
  const long long news0 = g_news.load();
  const auto t0 = Clock::now();
  for (auto _ : state) {
    index.Search(q, 1, hits);
    benchmark::DoNotOptimize(hits.data());
  }
  const double search_s =
      std::chrono::duration<double>(Clock::now() - t0).count() / double(state.iterations());
  state.counters["allocs_per_query"] = double(g_news.load() - news0) / state.iterations();
  state.counters["scan_Bps"] =
      benchmark::Counter(double(bytes), benchmark::Counter::kIsIterationInvariantRate);
  state.counters["read_Bps"] = double(bytes) / best_read;
  state.counters["read_pass_us"] = 1e6 * best_read;
  state.counters["x_read_pass"] = search_s / best_read;  // 1.0: at the bandwidth bound
  state.SetBytesProcessed(static_cast<int64_t>(bytes) * state.iterations());
  g_retrieve_results[n] = {1e6 * search_s, 1e6 * best_read};
}
BENCHMARK(BM_Retrieve)->RangeMultiplier(10)->Range(1000, 1000000)->Unit(benchmark::kMicrosecond);

// ---- approximate (FAISS) vs exact retrieval: query time and recall@1, same rows, same run ----
// Queries are stored rows plus Gaussian noise of half their norm (cosine ~0.9 to their source),
// the regime of retrieval, where the live view resembles a stored one; recall@1 is agreement
// with the exact index's top-1 on the same query.
constexpr int kAnnQueries = 200;
constexpr int kAnnDim = 256;

struct AnnCase {
  Eigen::Index n = 0;
  RowMajorMatrixXf features, queries;
  std::vector<int> row_demo;
  std::unique_ptr<ExactCosineIndex> exact;
  std::vector<int> truth;  // exact top-1 row of each query
  double exact_us = 0;     // exact query time, mean over the queries
  std::map<int, std::unique_ptr<FeatureIndex>> indexes;
  std::map<int, double> build_s;
};

struct AnnResult {
  Eigen::Index n;
  std::string kind;
  double query_us, exact_us, recall, build_s;
};
std::vector<AnnResult> g_ann_results;

const char* AnnKindName(int kind) {
  return kind == 0 ? "exact" : kind == 1 ? "faiss-hnsw" : "faiss-ivf";
}

AnnCase& AnnCaseFor(Eigen::Index n) {
  static AnnCase c;
  if (c.n == n) return c;
  c = AnnCase{};  // frees the previous size first
  c.n = n;
  c.features = RandomFeatures(n, kAnnDim);
  c.row_demo.assign(static_cast<std::size_t>(n), 0);
  c.exact = std::make_unique<ExactCosineIndex>(c.features, c.row_demo);
  std::mt19937 gen(11);
  std::uniform_int_distribution<Eigen::Index> pick(0, n - 1);
  std::normal_distribution<float> g;
  c.queries.resize(kAnnQueries, kAnnDim);
  for (int q = 0; q < kAnnQueries; ++q) {
    Eigen::VectorXf noise(kAnnDim);
    for (auto& v : noise) v = g(gen);
    const Eigen::VectorXf row = c.features.row(pick(gen)).transpose();
    c.queries.row(q) = (row + noise * (0.5f * row.norm() / noise.norm())).transpose();
  }
  std::vector<SearchHit> hit(1);
  const auto t0 = Clock::now();
  for (int q = 0; q < kAnnQueries; ++q) {
    c.exact->Search({c.queries.row(q).data(), kAnnDim}, 1, hit);
    c.truth.push_back(hit[0].row);
  }
  c.exact_us = 1e6 * std::chrono::duration<double>(Clock::now() - t0).count() / kAnnQueries;
  return c;
}

FeatureIndex& AnnIndexFor(AnnCase& c, int kind) {
  if (kind == 0) return *c.exact;
  auto it = c.indexes.find(kind);
  if (it != c.indexes.end()) return *it->second;
  FaissIndexConfig config;
  config.type = kind == 1 ? FaissIndexConfig::Type::kHnswFlat : FaissIndexConfig::Type::kIvfFlat;
  const std::string what = std::string(AnnKindName(kind)) + " over " + std::to_string(c.n);
  config.progress = [&what](std::int64_t done, std::int64_t total) {
    std::fprintf(stderr, "\r[bench] building %s rows: %3.0f%%", what.c_str(),
                 100.0 * double(done) / double(total));
    if (done == total) std::fprintf(stderr, "\n");
  };
  const auto t0 = Clock::now();
  auto index = std::make_unique<FaissIndex>(c.features, c.row_demo, config);
  c.build_s[kind] = std::chrono::duration<double>(Clock::now() - t0).count();
  return *(c.indexes[kind] = std::move(index));
}

void BM_RetrieveApproximateAt(benchmark::State& state, Eigen::Index n, int kind) {
  if (kind != 0 && !FaissAvailable()) {
    state.SkipWithError("built without FAISS (apt-get install libfaiss-dev)");
    return;
  }
  AnnCase& c = AnnCaseFor(n);
  FeatureIndex& index = AnnIndexFor(c, kind);
  std::vector<SearchHit> hit(1);
  int agree = 0;
  for (int q = 0; q < kAnnQueries; ++q) {
    index.Search({c.queries.row(q).data(), kAnnDim}, 1, hit);
    agree += hit[0].row == c.truth[static_cast<std::size_t>(q)];
  }
  int q = 0;
  const long long news0 = g_news.load();
  const auto t0 = Clock::now();
  for (auto _ : state) {
    index.Search({c.queries.row(q).data(), kAnnDim}, 1, hit);
    benchmark::DoNotOptimize(hit.data());
    q = (q + 1) % kAnnQueries;
  }
  const double query_us =
      1e6 * std::chrono::duration<double>(Clock::now() - t0).count() / double(state.iterations());
  const double recall = double(agree) / kAnnQueries;
  state.counters["allocs_per_query"] = double(g_news.load() - news0) / double(state.iterations());
  state.counters["recall_at_1"] = recall;
  state.counters["exact_us"] = c.exact_us;
  state.counters["speedup_vs_exact"] = c.exact_us / query_us;
  state.counters["build_s"] = kind == 0 ? 0.0 : c.build_s[kind];
  state.SetLabel(AnnKindName(kind));
  g_ann_results.push_back(
      {n, AnnKindName(kind), query_us, c.exact_us, recall, kind == 0 ? 0.0 : c.build_s[kind]});
}
// The HNSW build over 10^6 x 256 takes tens of minutes on 2 cores (FAISS builds the graph with
// ~10^4 inner products per row), so it runs only with --ann-full; exact and IVF run at 10^6.
void BM_RetrieveApproximate(benchmark::State& state) {
  BM_RetrieveApproximateAt(state, state.range(0), static_cast<int>(state.range(1)));
}
BENCHMARK(BM_RetrieveApproximate)
    ->ArgsProduct({{10000, 100000}, {0, 1, 2}})
    ->Args({1000000, 0})
    ->Args({1000000, 2})
    ->ArgNames({"rows", "kind"})
    ->Unit(benchmark::kMicrosecond);

void PrintAnnSummary() {
  if (g_ann_results.empty()) return;
  // Google Benchmark may run a case more than once (repetitions): the last run of each wins.
  std::map<std::pair<Eigen::Index, std::string>, AnnResult> last;
  for (const AnnResult& r : g_ann_results) last[{r.n, r.kind}] = r;
  std::printf(
      "\nretrieval over N x %d features on %s, %d near-duplicate queries (1 thread per query):\n",
      kAnnDim, rarbot::bench::CpuModelName().c_str(), kAnnQueries);
  std::printf("%9s %-11s %12s %12s %9s %10s %9s\n", "rows", "index", "query_us", "exact_us",
              "speed-up", "recall@1", "build_s");
  for (auto& [key, r] : last) {
    // The reference: the exact index's timed queries at the same size, when they ran.
    if (auto e = last.find({r.n, "exact"}); e != last.end()) r.exact_us = e->second.query_us;
    std::printf("%9lld %-11s %12.1f %12.1f %8.1fx %10.3f %9.1f\n", static_cast<long long>(r.n),
                r.kind.c_str(), r.query_us, r.exact_us, r.exact_us / r.query_us, r.recall,
                r.build_s);
  }
}

// ---- one servo step ----
RgbdImage BenchImage(unsigned seed) {
  RgbdImage img(kImage, kImage);
  std::mt19937 gen(seed);
  for (auto& v : img.rgb) v = static_cast<std::uint8_t>(gen() & 0xff);
  for (auto& v : img.depth) v = 0.3f + 0.001f * static_cast<float>(gen() % 100);
  return img;
}

class BenchRobot final : public Robot {
 public:
  RgbdImage view = BenchImage(7);
  Pose4 pose{0.4, 0.0, 0.3, 0.0};
  RgbdImage observe() override { return view; }  // a copy, as a camera driver returns one
  Pose4 ee_pose() override { return pose; }
  // Stays where it is: a steady state that never converges (unless the network predicts < gamma).
  MoveResult move_to(const Pose4&) override { return MoveResult::Ok(); }
  MoveResult apply_twist(const Twist&, double) override { return MoveResult::Ok(); }
  void set_gripper(double) override {}
  void stop() override {}
};

class AnalyticEncoder final : public Encoder {
 public:
  int Dim() const override { return 256; }
  void Encode(const RgbdImage& img, std::span<float> out) override {
    for (std::size_t i = 0; i < out.size(); ++i) out[i] = img.depth[i] + float(img.rgb[i]) * 1e-3f;
  }
  int ImageHeight() const override { return kImage; }
  int ImageWidth() const override { return kImage; }
  std::string EncoderName() const override { return "analytic"; }
  std::string WeightsHash() const override { return "0"; }
};
class AnalyticAligner final : public AlignmentPredictor {
 public:
  Pose4 Predict(const RgbdImage& a, const RgbdImage& b) override {
    return {1e-3 * (a.depth[0] - b.depth[0]), 0.02, 0, 0.1};
  }
  int ImageHeight() const override { return kImage; }
  int ImageWidth() const override { return kImage; }
  std::string Name() const override { return "analytic"; }
};

// Counts the allocations of each phase (decorators snapshot the global counter).
struct PhaseAllocs {
  long long encode = 0, align = 0, robot = 0;
};
class CountingEncoder final : public Encoder {
 public:
  CountingEncoder(Encoder& e, PhaseAllocs& c) : e_(e), c_(c) {}
  int Dim() const override { return e_.Dim(); }
  void Encode(const RgbdImage& img, std::span<float> out) override {
    const long long n0 = g_news.load();
    e_.Encode(img, out);
    c_.encode += g_news.load() - n0;
  }
  int ImageHeight() const override { return e_.ImageHeight(); }
  int ImageWidth() const override { return e_.ImageWidth(); }
  std::string EncoderName() const override { return e_.EncoderName(); }
  std::string WeightsHash() const override { return e_.WeightsHash(); }

 private:
  Encoder& e_;
  PhaseAllocs& c_;
};
class CountingAligner final : public AlignmentPredictor {
 public:
  CountingAligner(AlignmentPredictor& a, PhaseAllocs& c) : a_(a), c_(c) {}
  Pose4 Predict(const RgbdImage& l, const RgbdImage& g) override {
    const long long n0 = g_news.load();
    Pose4 d = a_.Predict(l, g);
    c_.align += g_news.load() - n0;
    return d;
  }
  int ImageHeight() const override { return a_.ImageHeight(); }
  int ImageWidth() const override { return a_.ImageWidth(); }
  std::string Name() const override { return a_.Name(); }

 private:
  AlignmentPredictor& a_;
  PhaseAllocs& c_;
};
class CountingRobot final : public Robot {
 public:
  CountingRobot(Robot& r, PhaseAllocs& c) : r_(r), c_(c) {}
  RgbdImage observe() override {
    return Count([&] { return r_.observe(); });
  }
  Pose4 ee_pose() override {
    return Count([&] { return r_.ee_pose(); });
  }
  MoveResult move_to(const Pose4& p) override {
    return Count([&] { return r_.move_to(p); });
  }
  MoveResult move_by(const Pose4& d) override {
    return Count([&] { return r_.move_by(d); });
  }
  MoveResult apply_twist(const Twist& t, double dt) override {
    return Count([&] { return r_.apply_twist(t, dt); });
  }
  void set_gripper(double c) override { r_.set_gripper(c); }
  void stop() override { r_.stop(); }
  double now() override { return r_.now(); }

 private:
  template <typename F>
  std::invoke_result_t<F> Count(F f) {
    const long long n0 = g_news.load();
    auto r = f();
    c_.robot += g_news.load() - n0;
    return r;
  }
  Robot& r_;
  PhaseAllocs& c_;
};

// Steps per Run(): the per-step figures are per servo iteration; the one allocation a Run makes
// at its end (the outcome message) is amortised over these.
constexpr int kStepsPerRun = 20;

void BM_ServoStep(benchmark::State& state) {
  const bool torch = !g_encoder_dir.empty() || !g_align_dir.empty();
  std::string label = "analytic";
  std::shared_ptr<Encoder> encoder;
  std::shared_ptr<AlignmentPredictor> aligner;
  if (torch) {
    if (g_encoder_dir.empty() || g_align_dir.empty()) {
      state.SkipWithError("--encoder-model and --align-model go together");
      return;
    }
    encoder = LoadEncoder(g_encoder_dir, g_threads);
    aligner = LoadAlignmentPredictor(g_align_dir, g_threads);
    // What each network runs (its manifest's AOTInductor backend, or TorchScript), for the label
    label = std::string("encoder:") + EncoderModel::Load(g_encoder_dir).BackendName() +
            ",align:" + AlignmentModel::Load(g_align_dir).BackendName();
  } else {
    encoder = std::make_shared<AnalyticEncoder>();
    aligner = std::make_shared<AnalyticAligner>();
  }
  const Eigen::Index rows = state.range(0);
  std::vector<Demo> demos(10);
  for (std::size_t i = 0; i < demos.size(); ++i)
    demos[i].bottleneck = BenchImage(100 + unsigned(i));
  std::vector<int> row_demo(static_cast<std::size_t>(rows));
  for (Eigen::Index i = 0; i < rows; ++i) row_demo[size_t(i)] = int(i % 10);
  ExactCosineIndex index(RandomFeatures(rows, encoder->Dim()), row_demo);
  PhaseAllocs phase;
  CountingEncoder cenc(*encoder, phase);
  CountingAligner calign(*aligner, phase);
  AlignConfig config;
  config.max_iterations =
      kStepsPerRun;  // the bench robot never converges: every Run() is kStepsPerRun steps
  ServoLoop loop(cenc, index, demos, calign, config, {});
  BenchRobot bench_robot;
  CountingRobot robot(bench_robot, phase);
  EpisodeRecord record;
  for (int w = 0; w < 3; ++w) loop.Run(robot, record);  // warm-up (LibTorch profiling runs)
  phase = {};
  double enc = 0, ret = 0, ali = 0, cmd = 0;
  long long steps = 0;
  const long long news0 = g_news.load();
  for (auto _ : state) {
    loop.Run(robot, record);
    for (const IterationRecord& it : record.iterations)
      enc += it.encode_ms, ret += it.retrieve_ms, ali += it.align_ms, cmd += it.command_ms;
    steps += static_cast<long long>(record.iterations.size());
  }
  const double n = double(steps);  // servo steps (a Run may converge before kStepsPerRun)
  const double total_allocs = double(g_news.load() - news0) / n;
  state.counters["encode_ms"] = enc / n;
  state.counters["retrieve_ms"] = ret / n;
  state.counters["align_ms"] = ali / n;
  state.counters["command_ms"] = cmd / n;
  state.counters["allocs_step"] = total_allocs;
  state.counters["allocs_encode"] = double(phase.encode) / n;
  state.counters["allocs_align"] = double(phase.align) / n;
  state.counters["allocs_robot"] = double(phase.robot) / n;  // observe() returns an image by value
  state.counters["allocs_runtime"] =
      total_allocs - double(phase.encode + phase.align + phase.robot) / n;
  state.counters["step_ms"] = (enc + ret + ali + cmd) / n;
  state.SetLabel(label);
}
BENCHMARK(BM_ServoStep)->Arg(1000)->Unit(benchmark::kMillisecond);

}  // namespace

int main(int argc, char** argv) {
  // --models DIR, --encoder-model DIR, --align-model DIR, --threads N (the models' intra-op
  // threads, default 1) and --ann-full are ours; everything
  // else goes to Google Benchmark.
  std::vector<char*> rest;
  std::string models_dir;
  for (int i = 0; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--models" && i + 1 < argc) {
      models_dir = argv[++i];
    } else if (arg == "--encoder-model" && i + 1 < argc) {
      g_encoder_dir = argv[++i];
    } else if (arg == "--align-model" && i + 1 < argc) {
      g_align_dir = argv[++i];
    } else if (arg == "--threads" && i + 1 < argc) {
      g_threads = std::max(1, std::atoi(argv[++i]));
    } else if (arg == "--ann-full") {
      benchmark::RegisterBenchmark(
          "BM_RetrieveApproximate/rows:1000000/kind:1",
          [](benchmark::State& st) { BM_RetrieveApproximateAt(st, 1000000, 1); })
          ->Unit(benchmark::kMicrosecond);
    } else {
      rest.push_back(argv[i]);
    }
  }
  if (const char* env = std::getenv("RARBOT_BENCH_MODELS"); models_dir.empty() && env)
    models_dir = env;
  if (!models_dir.empty()) {
    if (g_encoder_dir.empty()) g_encoder_dir = models_dir + "/encoder";
    if (g_align_dir.empty()) g_align_dir = models_dir + "/align";
  }
  int n = static_cast<int>(rest.size());
  benchmark::Initialize(&n, rest.data());
  if (benchmark::ReportUnrecognizedArguments(n, rest.data())) return 1;
  rarbot::bench::AddCpuModelContext();
  benchmark::RunSpecifiedBenchmarks();
  PrintRetrieveSummary();
  PrintAnnSummary();
  benchmark::Shutdown();
  return 0;
}
