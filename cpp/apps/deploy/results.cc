#include "results.h"

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <stdexcept>

#include "deploy/options.h"

namespace rarbot::deploy {
namespace {

std::string StringOr(const nlohmann::json& extra, const char* key, const char* fallback) {
  return extra.contains(key) && extra[key].is_string() ? extra[key].get<std::string>()
                                                       : std::string(fallback);
}

nlohmann::json ToJson(const std::map<std::string, Tally>& tallies) {
  nlohmann::json out = nlohmann::json::object();
  for (const auto& [name, t] : tallies)
    out[name] = {{"episodes", t.episodes}, {"success", t.success}, {"rate", t.Rate()}};
  return out;
}

}  // namespace

void Results::Add(const runtime::EpisodeRecord& record, bool success, double seconds) {
  const std::string split = StringOr(record.extra, "split", "unknown");
  const std::string task = StringOr(record.extra, "task", "unknown");
  by_split_[split].Add(success);
  by_task_[task].Add(success);
  by_object_[record.object].Add(success);
  object_split_[record.object] = split;
  object_task_[record.object] = task;
  ++outcomes_[std::string(runtime::OutcomeName(record.outcome))];
  episodes_.push_back({{"episode", record.episode},
                       {"object", record.object},
                       {"split", split},
                       {"task", task},
                       {"seed", record.seed},
                       {"success", success},
                       {"outcome", runtime::OutcomeName(record.outcome)},
                       {"reason", record.detail},
                       {"task_detail", StringOr(record.extra, "task_detail", "")},
                       {"retrieved", record.demo_object},
                       {"similarity", record.similarity},
                       {"iterations", record.iterations.size()},
                       {"seconds", seconds}});
}

void Results::PrintSummary() const {
  std::printf("\n%-12s %-14s %8s %8s\n", "group", "name", "episodes", "success");
  for (const auto& [name, t] : by_split_)
    std::printf("%-12s %-14s %8d %7.1f%%\n", "split", name.c_str(), t.episodes, 100 * t.Rate());
  for (const auto& [name, t] : by_task_)
    std::printf("%-12s %-14s %8d %7.1f%%\n", "task", name.c_str(), t.episodes, 100 * t.Rate());
  std::printf("outcomes:");
  for (const auto& [name, n] : outcomes_) std::printf(" %s=%d", name.c_str(), n);
  std::printf("\n");
}

nlohmann::json Results::Document(nlohmann::json header) const {
  nlohmann::json by_object = ToJson(by_object_);
  for (auto& [name, entry] : by_object.items()) {
    entry["split"] = object_split_.at(name);
    entry["task"] = object_task_.at(name);
  }
  header["summary"] = {{"by_split", ToJson(by_split_)},
                       {"by_task", ToJson(by_task_)},
                       {"by_object", by_object},
                       {"outcomes", outcomes_}};
  header["episodes"] = episodes_;
  return header;
}

void PrintEpisodeLine(int index, int total, const runtime::EpisodeRecord& record, bool success,
                      double seconds) {
  std::printf(
      "[%d/%d] %-16s %-6s %-12s %s  retrieved %-16s sim %.3f  %2zu %s  %.1f s  %s  %s%s%s\n",
      index + 1, total, record.object.c_str(), StringOr(record.extra, "split", "-").c_str(),
      StringOr(record.extra, "task", "-").c_str(), success ? "SUCCESS" : "FAIL   ",
      record.demo_object.c_str(), record.similarity,
      record.policy_steps.empty() ? record.iterations.size() : record.policy_steps.size(),
      record.policy_steps.empty() ? "its" : "steps", seconds,
      std::string(runtime::OutcomeName(record.outcome)).c_str(),
      StringOr(record.extra, "task_detail", "").c_str(), record.detail.empty() ? "" : "; ",
      record.detail.c_str());
  std::fflush(stdout);
}

void WriteResults(const DeployOptions& o, const Results& results, const std::string& stopped) {
  WriteJsonAtomically(o.out_path,
                      results.Document({{"format", "rarbot.results"},
                                        {"method", o.method.method},
                                        {"robot", o.robot.url},
                                        {"buffer", o.paths.buffer.string()},
                                        {"align_model", o.paths.alignment_model.string()},
                                        {"encoder_model", o.paths.encoder_model.string()},
                                        {"episodes_per_object", o.episodes},
                                        {"seed", o.seed},
                                        {"stopped", stopped}}));
}

void WriteJsonAtomically(const std::filesystem::path& path, const nlohmann::json& doc) {
  const std::filesystem::path tmp = path.string() + ".tmp";
  {
    std::ofstream out(tmp);
    if (!out)
      throw std::runtime_error("--out " + path.string() + ": cannot write " + tmp.string() + " (" +
                               std::strerror(errno) + ")");
    out << doc.dump(2) << "\n";
    out.flush();
    if (!out)
      throw std::runtime_error("--out " + path.string() + ": writing " + tmp.string() +
                               " failed (" + std::strerror(errno) + ")");
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec)
    throw std::runtime_error("--out " + path.string() + ": cannot rename " + tmp.string() +
                             " over it (" + ec.message() + ")");
}

}  // namespace rarbot::deploy
