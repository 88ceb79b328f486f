#include "rarbot/runtime/episode_record.h"

#include <stdexcept>

namespace rarbot::runtime {
namespace {

nlohmann::json PoseJson(const Pose4& p) { return nlohmann::json::array({p.x, p.y, p.z, p.theta}); }

Pose4 PoseFrom(const nlohmann::json& j, const char* field) {
  if (!j.is_array() || j.size() != 4)
    throw std::invalid_argument(std::string("episode record: field '") + field +
                                "' must be [x, y, z, theta]");
  return {j[0].get<double>(), j[1].get<double>(), j[2].get<double>(), j[3].get<double>()};
}

nlohmann::json TwistJson(const Twist& t) {
  return nlohmann::json::array({t.v.x(), t.v.y(), t.v.z(), t.w.x(), t.w.y(), t.w.z()});
}

Twist TwistFrom(const nlohmann::json& j, const char* field) {
  if (!j.is_array() || j.size() != 6)
    throw std::invalid_argument(std::string("episode record: field '") + field +
                                "' must be [vx, vy, vz, wx, wy, wz]");
  Twist t;
  t.v = Vec3(j[0].get<double>(), j[1].get<double>(), j[2].get<double>());
  t.w = Vec3(j[3].get<double>(), j[4].get<double>(), j[5].get<double>());
  return t;
}

const nlohmann::json& Field(const nlohmann::json& j, const char* name) {
  auto it = j.find(name);
  if (it == j.end())
    throw std::invalid_argument(std::string("episode record: missing field '") + name + "'");
  return *it;
}

}  // namespace

nlohmann::json ToJson(const EpisodeRecord& r) {
  nlohmann::json its = nlohmann::json::array();
  for (const auto& it : r.iterations) {
    nlohmann::json one = {{"iteration", it.iteration},
                          {"demo", it.demo},
                          {"similarity", it.similarity},
                          {"predicted", PoseJson(it.predicted)},
                          {"commanded", PoseJson(it.commanded)},
                          {"registration", it.registration},
                          {"correlation", it.correlation},
                          {"timings_ms",
                           {{"encode", it.encode_ms},
                            {"retrieve", it.retrieve_ms},
                            {"align", it.align_ms},
                            {"command", it.command_ms}}}};
    if (it.executed) one["executed"] = PoseJson(*it.executed);
    its.push_back(std::move(one));
  }
  nlohmann::json steps = nlohmann::json::array();
  for (const auto& st : r.policy_steps) {
    nlohmann::json one = {
        {"step", st.step},
        {"twist", TwistJson(st.twist)},
        {"gripper", st.gripper},
        {"demo", st.demo},
        {"demo_step", st.demo_step},
        {"similarity", st.similarity},
        {"timings_ms",
         {{"observe", st.observe_ms}, {"act", st.act_ms}, {"command", st.command_ms}}}};
    if (st.executed) one["executed"] = TwistJson(*st.executed);
    steps.push_back(std::move(one));
  }
  return {{"format", kEpisodeRecordFormat},
          {"schema_version", kEpisodeRecordSchemaVersion},
          {"method", r.method},
          {"episode", r.episode},
          {"object", r.object},
          {"seed", r.seed},
          {"retrieved",
           {{"demo", r.demo},
            {"name", r.demo_name},
            {"object", r.demo_object},
            {"similarity", r.similarity}}},
          {"iterations", std::move(its)},
          {"aligned", r.aligned},
          {"refinement", r.refinement},
          {"replay_steps", r.replay_steps},
          {"replay_clipped_steps", r.replay_clipped_steps},
          {"replay_max_clip", r.replay_max_clip},
          {"align_s", r.align_s},
          {"replay_s", r.replay_s},
          {"align_robot_s", r.align_robot_s},
          {"replay_robot_s", r.replay_robot_s},
          {"outcome", std::string(OutcomeName(r.outcome))},
          {"success", r.outcome == Outcome::kSuccess},
          {"reason", r.detail},
          {"extra", r.extra},
          {"policy_steps", std::move(steps)}};
}

EpisodeRecord EpisodeRecordFromJson(const nlohmann::json& j) {
  if (Field(j, "format") != kEpisodeRecordFormat)
    throw std::invalid_argument(std::string("episode record: field 'format' is ") +
                                Field(j, "format").dump() + " (expected \"" + kEpisodeRecordFormat +
                                "\")");
  if (Field(j, "schema_version").get<int>() != kEpisodeRecordSchemaVersion)
    throw std::invalid_argument("episode record: field 'schema_version' is " +
                                Field(j, "schema_version").dump() + " (expected " +
                                std::to_string(kEpisodeRecordSchemaVersion) + ")");
  EpisodeRecord r;
  r.episode = Field(j, "episode").get<int>();
  r.object = Field(j, "object").get<std::string>();
  r.seed = Field(j, "seed").get<std::uint64_t>();
  const auto& ret = Field(j, "retrieved");
  r.demo = Field(ret, "demo").get<int>();
  r.demo_name = Field(ret, "name").get<std::string>();
  r.demo_object = Field(ret, "object").get<std::string>();
  r.similarity = Field(ret, "similarity").get<float>();
  for (const auto& it : Field(j, "iterations")) {
    IterationRecord ir;
    ir.iteration = Field(it, "iteration").get<int>();
    ir.demo = Field(it, "demo").get<int>();
    ir.similarity = Field(it, "similarity").get<float>();
    ir.predicted = PoseFrom(Field(it, "predicted"), "predicted");
    ir.commanded = PoseFrom(Field(it, "commanded"), "commanded");
    ir.registration = it.value("registration", false);  // added within schema 1
    ir.correlation = it.value("correlation", 0.0);
    if (it.contains("executed")) ir.executed = PoseFrom(it["executed"], "executed");
    const auto& t = Field(it, "timings_ms");
    ir.encode_ms = Field(t, "encode").get<double>();
    ir.retrieve_ms = Field(t, "retrieve").get<double>();
    ir.align_ms = Field(t, "align").get<double>();
    ir.command_ms = Field(t, "command").get<double>();
    r.iterations.push_back(ir);
  }
  r.aligned = Field(j, "aligned").get<bool>();
  r.refinement = j.value("refinement", std::string());
  r.replay_steps = Field(j, "replay_steps").get<int>();
  r.replay_clipped_steps = j.value("replay_clipped_steps", 0);  // added within schema 1
  r.replay_max_clip = j.value("replay_max_clip", 0.0);
  r.align_s = Field(j, "align_s").get<double>();
  r.replay_s = Field(j, "replay_s").get<double>();
  // Added within schema 1; records written before them read as 0.
  r.align_robot_s = j.value("align_robot_s", 0.0);
  r.replay_robot_s = j.value("replay_robot_s", 0.0);
  r.outcome = OutcomeFromName(Field(j, "outcome").get<std::string>());
  r.detail = Field(j, "reason").get<std::string>();
  r.extra = Field(j, "extra");
  // Added within schema 1 with the baselines: records written before them are the method's.
  r.method = j.value("method", std::string("rar"));
  if (j.contains("policy_steps")) {
    for (const auto& st : j["policy_steps"]) {
      PolicyStepRecord ps;
      ps.step = Field(st, "step").get<int>();
      ps.twist = TwistFrom(Field(st, "twist"), "twist");
      ps.gripper = Field(st, "gripper").get<double>();
      ps.demo = Field(st, "demo").get<int>();
      ps.demo_step = Field(st, "demo_step").get<int>();
      ps.similarity = Field(st, "similarity").get<float>();
      if (st.contains("executed")) ps.executed = TwistFrom(st["executed"], "executed");
      const auto& t = Field(st, "timings_ms");
      ps.observe_ms = Field(t, "observe").get<double>();
      ps.act_ms = Field(t, "act").get<double>();
      ps.command_ms = Field(t, "command").get<double>();
      r.policy_steps.push_back(ps);
    }
  }
  return r;
}

EpisodeRecordWriter::EpisodeRecordWriter(const std::filesystem::path& path, bool append)
    : path_(path), out_(path, append ? std::ios::app : std::ios::trunc) {
  if (!out_)
    throw std::runtime_error("cannot open episode records file " + path.string() + " for writing");
}

void EpisodeRecordWriter::Write(const EpisodeRecord& record) {
  out_ << ToJson(record).dump() << '\n';
  out_.flush();
  if (!out_) throw std::runtime_error("writing episode record to " + path_.string() + " failed");
}

std::vector<EpisodeRecord> ReadEpisodeRecords(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot open episode records file " + path.string());
  std::vector<EpisodeRecord> out;
  std::string line;
  for (int n = 1; std::getline(in, line); ++n) {
    if (line.empty()) continue;
    try {
      out.push_back(EpisodeRecordFromJson(nlohmann::json::parse(line)));
    } catch (const std::exception& e) {
      throw std::invalid_argument(path.string() + ":" + std::to_string(n) + ": " + e.what());
    }
  }
  return out;
}

}  // namespace rarbot::runtime
