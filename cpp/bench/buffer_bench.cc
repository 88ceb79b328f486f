// Memory-buffer throughput for 128x128 RGB-D demonstrations (64 observations, ~7.3 MB per file),
// each beside the reference that does the same I/O without the format, measured in the same run:
//  - loads beside a plain sequential read() of the same file's bytes. Reads are from the page
//    cache for both (the file was just written), so the ratio is the cost of HDF5 parsing,
//    checksums and copies over raw bytes, not of the disk;
//  - appends (HDF5 write + fsync + sha256 + rename + directory fsync + manifest rewrite) beside a
//    write() + fsync() of the same file's bytes into a new file: both wait for the disk, so the
//    ratio is the cost of the format, the checksum and the manifest over a durable raw write.
// Rates are payload MB/s, wall-clock (UseRealTime), like the Python bench; the CPU model is in
// the context header.
#include <benchmark/benchmark.h>
#include <fcntl.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "bench_cpu.h"
#include "rarbot/buffer.h"

namespace rarbot {
namespace {

namespace fs = std::filesystem;
constexpr int kSize = 128, kObs = 64;
constexpr const char* kReadReference = "BM_RawSequentialRead";
constexpr const char* kWriteReference = "BM_WriteFsync";

Demonstration MakeDemo() {
  std::mt19937 gen(3);
  Demonstration d;
  d.object_id = "bench";
  d.object_class = "mug";
  d.task = "grasp";
  d.split = "train";
  d.bottleneck = RgbdImage(kSize, kSize);
  const size_t px = static_cast<size_t>(kSize) * kSize;
  d.obs_rgb.resize(kObs * px * 3);
  d.obs_depth.resize(kObs * px);
  // Smooth images (like camera frames), so the gzip variant sees realistic redundancy.
  for (size_t i = 0; i < d.obs_rgb.size(); ++i)
    d.obs_rgb[i] = static_cast<std::uint8_t>((i / 3 % kSize) + gen() % 8);
  for (size_t i = 0; i < d.obs_depth.size(); ++i)
    d.obs_depth[i] = 0.3f + 0.001f * static_cast<float>(i % kSize);
  d.bottleneck.rgb.assign(d.obs_rgb.begin(), d.obs_rgb.begin() + static_cast<long>(px * 3));
  d.bottleneck.depth.assign(d.obs_depth.begin(), d.obs_depth.begin() + static_cast<long>(px));
  d.obs_pose.assign(kObs, Pose4{0.1, 0.2, 0.3, 0.4});
  d.obs_label.assign(kObs, Pose4{0.01, 0.02, 0.03, 0.04});
  d.traj_twist.assign(100, Twist{});
  d.traj_gripper.assign(100, 0.5);
  return d;
}

double PayloadBytes(const Demonstration& d) {
  return static_cast<double>(d.obs_rgb.size() + 4 * d.obs_depth.size() + 64 * d.obs_pose.size());
}

struct Fixture {
  fs::path dir = fs::temp_directory_path() / ("rarbot-buffer-bench-" + std::to_string(::getpid()));
  Demonstration demo = MakeDemo();
  std::string name, gzip_name, plain_name;
  MemoryBuffer buffer = [this] {
    fs::remove_all(dir);
    return MemoryBuffer::Create(dir);
  }();
  Fixture() {
    name = buffer.Append(demo);
    gzip_name = buffer.Append(demo, WriteOptions{1});
    plain_name = buffer.Append(demo, WriteOptions{0, /*checksum=*/false});
  }
  ~Fixture() { fs::remove_all(dir); }
};

Fixture& Data() {
  static Fixture f;
  return f;
}

void SetCounters(benchmark::State& state, double bytes) {
  state.SetItemsProcessed(state.iterations() * kObs);  // observations/s
  state.SetBytesProcessed(static_cast<int64_t>(static_cast<double>(state.iterations()) * bytes));
}

void BM_RawSequentialRead(benchmark::State& state) {
  Fixture& f = Data();
  const fs::path path = f.dir / (f.name + ".h5");
  std::vector<char> block(1 << 20);
  for (auto _ : state) {
    int fd = ::open(path.c_str(), O_RDONLY);
    ssize_t n = 0;
    while ((n = ::read(fd, block.data(), block.size())) > 0) benchmark::DoNotOptimize(block.data());
    ::close(fd);
  }
  SetCounters(state, PayloadBytes(f.demo));
}
BENCHMARK(BM_RawSequentialRead)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_Load(benchmark::State& state) {
  Fixture& f = Data();
  for (auto _ : state) benchmark::DoNotOptimize(f.buffer.Load(f.name));
  SetCounters(state, PayloadBytes(f.demo));
}
BENCHMARK(BM_Load)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_LoadGzip(benchmark::State& state) {
  Fixture& f = Data();
  for (auto _ : state) benchmark::DoNotOptimize(f.buffer.Load(f.gzip_name));
  SetCounters(state, PayloadBytes(f.demo));
}
BENCHMARK(BM_LoadGzip)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_LoadNoChecksum(benchmark::State& state) {
  Fixture& f = Data();
  for (auto _ : state) benchmark::DoNotOptimize(f.buffer.Load(f.plain_name));
  SetCounters(state, PayloadBytes(f.demo));
}
BENCHMARK(BM_LoadNoChecksum)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_LoadWithoutObservations(benchmark::State& state) {
  Fixture& f = Data();
  for (auto _ : state) benchmark::DoNotOptimize(f.buffer.Load(f.name, false));
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_LoadWithoutObservations)->Unit(benchmark::kMillisecond)->UseRealTime();

// The appends' reference: write() + fsync() of the bytes of an appended file, into a new file
// each iteration as Append writes one (the files go with the fixture's directory).
void BM_WriteFsync(benchmark::State& state) {
  Fixture& f = Data();
  std::ifstream in(f.dir / (f.name + ".h5"), std::ios::binary);
  const std::vector<char> bytes((std::istreambuf_iterator<char>(in)),
                                std::istreambuf_iterator<char>());
  if (bytes.empty()) throw std::runtime_error("buffer bench: the appended file is empty");
  int i = 0;
  for (auto _ : state) {
    const fs::path path = f.dir / ("write-fsync-" + std::to_string(i++) + ".bin");
    const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    std::size_t done = 0;
    while (fd >= 0 && done < bytes.size()) {
      const ssize_t n = ::write(fd, bytes.data() + done, bytes.size() - done);
      if (n <= 0) break;
      done += static_cast<std::size_t>(n);
    }
    if (fd < 0 || done != bytes.size() || ::fsync(fd) != 0) {
      state.SkipWithError(("write + fsync of " + path.string() + " failed").c_str());
      if (fd >= 0) ::close(fd);
      break;
    }
    ::close(fd);
  }
  SetCounters(state, PayloadBytes(f.demo));
}
BENCHMARK(BM_WriteFsync)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(8);

// Append = write + fsync + sha256 + rename + manifest rewrite: durable, so fsync-bound.
void BM_Append(benchmark::State& state) {
  Fixture& f = Data();
  for (auto _ : state) benchmark::DoNotOptimize(f.buffer.Append(f.demo));
  SetCounters(state, PayloadBytes(f.demo));
}
BENCHMARK(BM_Append)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(8);

class RatioReporter : public benchmark::ConsoleReporter {
 public:
  void ReportRuns(const std::vector<Run>& runs) override {
    for (const Run& r : runs) {
      auto it = r.counters.find("bytes_per_second");
      if (it != r.counters.end()) mbps_[r.benchmark_name()] = it->second.value / 1e6;
    }
    ConsoleReporter::ReportRuns(runs);
  }
  void Finalize() override {
    ConsoleReporter::Finalize();
    double read_ref = 0.0, write_ref = 0.0;  // names carry suffixes such as "/real_time"
    for (const auto& [name, mbps] : mbps_) {
      if (name.starts_with(kReadReference)) read_ref = mbps;
      if (name.starts_with(kWriteReference)) write_ref = mbps;
    }
    std::printf(
        "\nbuffer throughput on %s, %dx%d RGB-D, %d observations per demo (payload MB/s);\n"
        "references: %s = %.0f MB/s for reads, %s = %.0f MB/s for writes\n",
        bench::CpuModelName().c_str(), kSize, kSize, kObs, kReadReference, read_ref,
        kWriteReference, write_ref);
    for (const auto& [name, mbps] : mbps_) {
      const bool write = name.starts_with("BM_Append") || name.starts_with(kWriteReference);
      const double ref = write ? write_ref : read_ref;
      std::printf("  %-38s %9.1f MB/s   %6.3f x %s\n", name.c_str(), mbps,
                  ref > 0 ? mbps / ref : 0.0, write ? kWriteReference : kReadReference);
    }
  }

 private:
  std::map<std::string, double> mbps_;
};

}  // namespace
}  // namespace rarbot

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  rarbot::bench::AddCpuModelContext();
  rarbot::RatioReporter reporter;
  benchmark::RunSpecifiedBenchmarks(&reporter);
  benchmark::Shutdown();
  return 0;
}
