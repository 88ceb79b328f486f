// rarbot-deploy's results: tallies by split, task and object, the per-episode progress lines and
// the results JSON (written atomically: a temporary file renamed over the target, checked).
#pragma once

#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <string>

#include "rarbot/runtime/episode_record.h"

namespace rarbot::deploy {

struct DeployOptions;  // options.h

struct Tally {
  int episodes = 0, success = 0;
  void Add(bool ok) { ++episodes, success += ok; }
  double Rate() const { return episodes ? double(success) / episodes : 0.0; }
};

class Results {
 public:
  // One finished episode: its record (object, extra.split / extra.task when a simulator judged
  // it), whether it succeeded and its wall time.
  void Add(const runtime::EpisodeRecord& record, bool success, double seconds);
  void PrintSummary() const;
  // The results JSON document: `header` fields, then summary and episodes.
  nlohmann::json Document(nlohmann::json header) const;

 private:
  std::map<std::string, Tally> by_split_, by_task_, by_object_;
  std::map<std::string, std::string> object_split_, object_task_;
  std::map<std::string, int> outcomes_;
  nlohmann::json episodes_ = nlohmann::json::array();
};

// The progress line of the run's `index`-th episode (of `total`).
void PrintEpisodeLine(int index, int total, const runtime::EpisodeRecord& record, bool success,
                      double seconds);

// The results JSON of the run (format "rarbot.results"): what ran (method, robot, paths,
// episodes per object, base seed, why it stopped early: `stopped`, empty when it did not), then
// the summary and the episodes, written atomically to --out.
void WriteResults(const DeployOptions& options, const Results& results, const std::string& stopped);

// Writes `doc` to `path` through `path`.tmp + rename; throws std::runtime_error naming the path
// when it cannot be written (so a bad --out fails loudly instead of losing the run).
void WriteJsonAtomically(const std::filesystem::path& path, const nlohmann::json& doc);

}  // namespace rarbot::deploy
