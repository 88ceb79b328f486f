// The CPU model every benchmark names beside its figures: lscpu's "Model name", which on x86 and
// most ARM kernels is /proc/cpuinfo's "model name" (or "Model" / "Hardware" where that is
// missing). Put into Google Benchmark's context (console header and --benchmark_out JSON).
#pragma once

#include <benchmark/benchmark.h>

#include <fstream>
#include <string>

namespace rarbot::bench {

inline std::string CpuModelName() {
  std::ifstream in("/proc/cpuinfo");
  std::string line;
  for (const char* key : {"model name", "Model", "Hardware"}) {
    in.clear();
    in.seekg(0);
    while (std::getline(in, line)) {
      const auto colon = line.find(':');
      if (colon == std::string::npos || line.rfind(key, 0) != 0) continue;
      std::string value = line.substr(colon + 1);
      value.erase(0, value.find_first_not_of(" \t"));
      if (!value.empty()) return value;
    }
  }
  return "unknown CPU";
}

// Call before benchmark::RunSpecifiedBenchmarks: the console reporter prints it in the context
// header ("cpu_model: ...") and the JSON reporter writes it under "context".
inline void AddCpuModelContext() { benchmark::AddCustomContext("cpu_model", CpuModelName()); }

}  // namespace rarbot::bench
