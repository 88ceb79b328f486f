#include "rarbot/runtime/episode_record.h"

#include <gtest/gtest.h>

#include <fstream>

#include "test_support.h"

namespace rarbot::runtime {
namespace {

EpisodeRecord Sample() {
  EpisodeRecord r;
  r.episode = 3;
  r.object = "mug_03";
  r.seed = 42;
  r.demo = 1;
  r.demo_name = "demo_00001";
  r.demo_object = "mug_01";
  r.similarity = 0.875f;
  IterationRecord it;
  it.iteration = 0;
  it.demo = 1;
  it.similarity = 0.875f;
  it.predicted = {0.01, -0.02, 0.03, 0.1};
  it.commanded = {0.005, -0.01, 0.015, 0.05};
  it.encode_ms = 1.5;
  it.retrieve_ms = 0.25;
  it.align_ms = 3.0;
  it.command_ms = 10.0;
  r.iterations = {it, it};
  r.iterations[1].iteration = 1;
  r.iterations[1].registration = true;  // a refinement step
  r.iterations[1].correlation = 0.93;
  r.aligned = true;
  r.refinement = "converged after 1 steps";
  r.replay_steps = 40;
  r.align_s = 0.5;
  r.replay_s = 2.0;
  r.outcome = Outcome::kWatchdog;
  r.detail = "replay step took 1.2 s";
  r.extra = {{"task_success", false}};
  return r;
}

TEST(EpisodeRecord, SchemaHasTheDocumentedFields) {
  const nlohmann::json j = ToJson(Sample());
  EXPECT_EQ(j["format"], "rarbot.episode");
  EXPECT_EQ(j["schema_version"], 1);
  EXPECT_EQ(j["retrieved"]["name"], "demo_00001");
  EXPECT_FLOAT_EQ(j["retrieved"]["similarity"].get<float>(), 0.875f);
  ASSERT_EQ(j["iterations"].size(), 2u);
  const auto& it = j["iterations"][0];
  EXPECT_EQ(it["predicted"].size(), 4u);
  for (const char* key : {"encode", "retrieve", "align", "command"})
    EXPECT_TRUE(it["timings_ms"].contains(key)) << key;
  EXPECT_EQ(j["outcome"], "watchdog");
  EXPECT_EQ(j["success"], false);
  EXPECT_EQ(j["reason"], "replay step took 1.2 s");
  EXPECT_EQ(j["extra"]["task_success"], false);
}

TEST(EpisodeRecord, JsonLinesRoundTrip) {
  rarbot::testing::TempDir dir;
  const auto path = dir.path() / "episodes.jsonl";
  {
    EpisodeRecordWriter w(path);
    w.Write(Sample());
    EpisodeRecord second = Sample();
    second.episode = 4;
    second.outcome = Outcome::kSuccess;
    w.Write(second);
  }
  std::ifstream in(path);
  std::string line;
  int lines = 0;
  while (std::getline(in, line)) {
    ++lines;
    EXPECT_TRUE(nlohmann::json::accept(line)) << line;
  }
  EXPECT_EQ(lines, 2);
  const auto records = ReadEpisodeRecords(path);
  ASSERT_EQ(records.size(), 2u);
  EXPECT_EQ(records[0].outcome, Outcome::kWatchdog);
  EXPECT_EQ(records[1].outcome, Outcome::kSuccess);
  EXPECT_EQ(records[0].iterations[1].predicted, Sample().iterations[1].predicted);
  EXPECT_EQ(records[0].iterations[0].command_ms, 10.0);
  EXPECT_EQ(records[0].seed, 42u);
  EXPECT_FALSE(records[0].iterations[0].registration);
  EXPECT_TRUE(records[0].iterations[1].registration);
  EXPECT_EQ(records[0].iterations[1].correlation, 0.93);
  EXPECT_EQ(records[0].refinement, "converged after 1 steps");
}

// What the driver executed after its own clipping is stored beside what the runtime asked for,
// and only when the driver says (the field is absent otherwise).
TEST(EpisodeRecord, DriverExecutedCommandsRoundTrip) {
  EpisodeRecord r = Sample();
  r.iterations[0].executed = Pose4{0.004, -0.01, 0.015, 0.05};
  r.replay_clipped_steps = 3;
  r.replay_max_clip = 0.02;
  const nlohmann::json j = ToJson(r);
  EXPECT_TRUE(j["iterations"][0].contains("executed"));
  EXPECT_FALSE(j["iterations"][1].contains("executed"));
  const EpisodeRecord back = EpisodeRecordFromJson(j);
  ASSERT_TRUE(back.iterations[0].executed.has_value());
  EXPECT_EQ(*back.iterations[0].executed, *r.iterations[0].executed);
  EXPECT_FALSE(back.iterations[1].executed.has_value());
  EXPECT_EQ(back.replay_clipped_steps, 3);
  EXPECT_EQ(back.replay_max_clip, 0.02);
  nlohmann::json old = j;  // written before these fields existed (same schema version)
  old.erase("replay_clipped_steps");
  old.erase("replay_max_clip");
  EXPECT_EQ(EpisodeRecordFromJson(old).replay_clipped_steps, 0);
}

TEST(EpisodeRecord, RecordsWithoutTheRefinementFieldsReadAsNotRefined) {
  // written before the registration refinement existed (same schema version)
  nlohmann::json j = ToJson(Sample());
  j.erase("refinement");
  for (auto& it : j["iterations"]) {
    it.erase("registration");
    it.erase("correlation");
  }
  const EpisodeRecord r = EpisodeRecordFromJson(j);
  EXPECT_TRUE(r.refinement.empty());
  EXPECT_FALSE(r.iterations[1].registration);
  EXPECT_EQ(r.iterations[1].correlation, 0.0);
}

TEST(EpisodeRecord, BadLinesNameTheFileLineAndField) {
  rarbot::testing::TempDir dir;
  const auto path = dir.path() / "bad.jsonl";
  nlohmann::json j = ToJson(Sample());
  j.erase("outcome");
  std::ofstream(path) << ToJson(Sample()).dump() << "\n" << j.dump() << "\n";
  try {
    ReadEpisodeRecords(path);
    FAIL();
  } catch (const std::invalid_argument& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("bad.jsonl:2"), std::string::npos) << what;
    EXPECT_NE(what.find("'outcome'"), std::string::npos) << what;
  }
  EXPECT_THROW(EpisodeRecordWriter(dir.path() / "no" / "such" / "dir.jsonl"), std::runtime_error);
}

}  // namespace
}  // namespace rarbot::runtime
