// LoadRobotPlugin: every refusal names the library and what was wrong (dlopen's message, the
// missing symbol, both ABI versions, the plugin's own error, the bad config and its file);
// a working plugin's robot is destroyed, and its library closed, with the last shared_ptr; the
// simulated arm as a plugin observes, moves and judges episodes like the one in process.
#include <dlfcn.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <functional>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string>

#include "rarbot/plugin_robot.h"
#include "rarbot/robot_plugin.h"
#include "test_support.h"

namespace rarbot {
namespace {

using ::testing::AllOf;
using ::testing::HasSubstr;
using ::testing::Not;

const char* const kTrivial = RARBOT_TEST_TRIVIAL_PLUGIN;
const char* const kWrongAbi = RARBOT_TEST_WRONG_ABI_PLUGIN;
const char* const kMissingDestroy = RARBOT_TEST_MISSING_DESTROY_PLUGIN;
const char* const kThrowing = RARBOT_TEST_THROWING_PLUGIN;

// The message of the exception of type E that `load` throws (a failure when none is thrown).
template <typename E>
std::string ErrorOf(const std::function<void()>& load) {
  try {
    load();
  } catch (const E& e) {
    return e.what();
  } catch (const std::exception& e) {
    ADD_FAILURE() << "unexpected exception type: " << e.what();
    return e.what();
  }
  ADD_FAILURE() << "no exception thrown";
  return "";
}

void WriteFile(const std::filesystem::path& path, const std::string& text) {
  std::ofstream(path, std::ios::binary) << text;
}

// The test's own reference to a plugin library, to read the counters it exports.
class OwnHandle {
 public:
  explicit OwnHandle(const char* path) : handle_(dlopen(path, RTLD_NOW | RTLD_LOCAL)) {}
  ~OwnHandle() {
    if (handle_) dlclose(handle_);
  }
  OwnHandle(const OwnHandle&) = delete;
  OwnHandle& operator=(const OwnHandle&) = delete;
  int Call(const char* name) const {
    auto f = reinterpret_cast<int (*)()>(dlsym(handle_, name));
    EXPECT_NE(f, nullptr) << name << ": " << dlerror();
    return f ? f() : -1;
  }
  bool ok() const { return handle_ != nullptr; }

 private:
  void* handle_;
};

bool IsLoaded(const char* path) {
  void* handle = dlopen(path, RTLD_NOW | RTLD_NOLOAD);
  if (handle) dlclose(handle);
  return handle != nullptr;
}

TEST(PluginLoader, TrivialPluginWorksAndIsDestroyedWithTheLastReference) {
  OwnHandle own(kTrivial);
  ASSERT_TRUE(own.ok()) << dlerror();
  const int created = own.Call("rarbot_test_created_count");
  const int destroyed = own.Call("rarbot_test_destroyed_count");

  std::shared_ptr<Robot> robot = LoadRobotPlugin(kTrivial, R"({"driver": "point_test"})");
  ASSERT_NE(robot, nullptr);
  EXPECT_EQ(own.Call("rarbot_test_created_count"), created + 1);
  EXPECT_EQ(robot->info().driver, "point_test");  // the config reached the plugin's factory
  const RgbdImage image = robot->observe();
  EXPECT_EQ(image.height, 4);
  EXPECT_EQ(image.width, 6);
  EXPECT_NO_THROW(CheckObservation(image, "trivial plugin"));
  ASSERT_TRUE(robot->move_by({0.05, 0.0, 0.0, 0.0}).ok);  // Robot's default move_by, host side
  EXPECT_NEAR(robot->ee_pose().x, 0.15, 1e-12);
  EXPECT_FALSE(robot->move_to({0.0, 0.0, std::nan(""), 0.0}).ok);
  EXPECT_EQ(robot->episode_control(), nullptr);

  std::shared_ptr<Robot> copy = robot;
  robot.reset();
  EXPECT_EQ(own.Call("rarbot_test_destroyed_count"), destroyed);  // one reference left
  copy.reset();
  EXPECT_EQ(own.Call("rarbot_test_destroyed_count"), destroyed + 1);
}

TEST(PluginLoader, EmptyConfigIsTheEmptyObjectAndRobotsAreIndependent) {
  std::shared_ptr<Robot> a = LoadRobotPlugin(kTrivial, "");
  std::shared_ptr<Robot> b = LoadRobotPlugin(kTrivial);
  EXPECT_EQ(a->info().driver, "point");
  ASSERT_TRUE(a->move_to({0.3, 0.0, 0.3, 0.0}).ok);
  EXPECT_NEAR(b->ee_pose().x, 0.1, 1e-12);
  a.reset();
  EXPECT_NEAR(b->ee_pose().x, 0.1, 1e-12);  // the library stays loaded for b
}

TEST(PluginLoader, LibraryIsClosedWhenTheLastRobotGoes) {
  std::shared_ptr<Robot> robot = LoadRobotPlugin(kTrivial, "{}");
  EXPECT_TRUE(IsLoaded(kTrivial));
  robot.reset();
  EXPECT_FALSE(IsLoaded(kTrivial)) << "dlclose did not unload " << kTrivial;
}

TEST(PluginLoader, MissingLibraryNamesThePathAndDlopensMessage) {
  rarbot::testing::TempDir dir;
  const auto path = dir.path() / "libno_such_robot.so";
  const std::string error = ErrorOf<std::runtime_error>([&] { LoadRobotPlugin(path, "{}"); });
  EXPECT_THAT(error, AllOf(HasSubstr(path.string()), HasSubstr("dlopen failed"),
                           HasSubstr("No such file")));
}

TEST(PluginLoader, FileThatIsNoLibraryIsRefused) {
  rarbot::testing::TempDir dir;
  const auto path = dir.path() / "librobot.so";
  WriteFile(path, "#!/bin/sh\necho not an ELF\n");
  const std::string error = ErrorOf<std::runtime_error>([&] { LoadRobotPlugin(path, "{}"); });
  EXPECT_THAT(error, AllOf(HasSubstr(path.string()), HasSubstr("dlopen failed")));
}

TEST(PluginLoader, WrongAbiVersionNamesBothVersions) {
  const std::string error = ErrorOf<std::runtime_error>([] { LoadRobotPlugin(kWrongAbi, "{}"); });
  EXPECT_THAT(error,
              AllOf(HasSubstr(kWrongAbi),
                    HasSubstr("ABI version " + std::to_string(RARBOT_ROBOT_ABI_VERSION + 41)),
                    HasSubstr("expects ABI version " + std::to_string(RARBOT_ROBOT_ABI_VERSION))));
  EXPECT_THAT(error, Not(HasSubstr("must never be called")));
}

TEST(PluginLoader, MissingSymbolIsNamed) {
  const std::string error =
      ErrorOf<std::runtime_error>([] { LoadRobotPlugin(kMissingDestroy, "{}"); });
  EXPECT_THAT(error, AllOf(HasSubstr(kMissingDestroy), HasSubstr("missing symbol"),
                           HasSubstr("'rarbot_robot_destroy'")));
  EXPECT_THAT(error, Not(HasSubstr("must never be called")));  // refused before create
}

TEST(PluginLoader, FactoryExceptionBecomesTheErrorMessage) {
  std::string error = ErrorOf<std::runtime_error>([] { LoadRobotPlugin(kThrowing, "{}"); });
  EXPECT_THAT(error, AllOf(HasSubstr(kThrowing), HasSubstr("returned no robot"),
                           HasSubstr("cannot reach the arm at 10.0.0.7: connection refused")));

  error = ErrorOf<std::runtime_error>([] { LoadRobotPlugin(kThrowing, R"({"throw": "int"})"); });
  EXPECT_THAT(error, AllOf(HasSubstr(kThrowing), HasSubstr("not a std::exception")));

  error =
      ErrorOf<std::runtime_error>([] { LoadRobotPlugin(kThrowing, R"({"return_null": true})"); });
  EXPECT_THAT(error, AllOf(HasSubstr(kThrowing), HasSubstr("factory returned no robot")));
}

TEST(PluginLoader, OverlongPluginMessageIsTruncatedSafely) {
  const std::string error = ErrorOf<std::runtime_error>(
      [] { LoadRobotPlugin(kThrowing, R"({"message_length": 100000})"); });
  EXPECT_THAT(error, AllOf(HasSubstr(kThrowing), HasSubstr("xxxxxxxx")));
  EXPECT_LT(error.size(), 4096u + 512u);  // the buffer's size plus the loader's own words
}

TEST(PluginLoader, InvalidJsonConfigIsRefusedNamingTheLibrary) {
  std::string error = ErrorOf<std::invalid_argument>([] { LoadRobotPlugin(kTrivial, "{oops"); });
  EXPECT_THAT(error, AllOf(HasSubstr(kTrivial), HasSubstr("not valid JSON")));
  error = ErrorOf<std::invalid_argument>([] { LoadRobotPlugin(kTrivial, "[1, 2]"); });
  EXPECT_THAT(error,
              AllOf(HasSubstr(kTrivial), HasSubstr("array"), HasSubstr("expected an object")));
}

TEST(PluginLoader, ConfigFileErrorsNameTheFile) {
  rarbot::testing::TempDir dir;
  const auto bad = dir.path() / "arm.json";
  WriteFile(bad, "{\"driver\": \"point\",}\n");
  std::string error =
      ErrorOf<std::invalid_argument>([&] { LoadRobotPluginFromFiles(kTrivial, bad); });
  EXPECT_THAT(error,
              AllOf(HasSubstr(kTrivial), HasSubstr(bad.string()), HasSubstr("not valid JSON")));

  const auto missing = dir.path() / "missing.json";
  error = ErrorOf<std::invalid_argument>([&] { LoadRobotPluginFromFiles(kTrivial, missing); });
  EXPECT_THAT(error, AllOf(HasSubstr(missing.string()), HasSubstr("cannot read")));

  const auto empty = dir.path() / "empty.json";
  WriteFile(empty, "\n");
  error = ErrorOf<std::invalid_argument>([&] { LoadRobotPluginFromFiles(kTrivial, empty); });
  EXPECT_THAT(error, AllOf(HasSubstr(empty.string()), HasSubstr("empty")));

  error = ErrorOf<std::invalid_argument>([&] { LoadRobotPluginFromFiles(kTrivial, dir.path()); });
  EXPECT_THAT(error, HasSubstr(dir.path().string()));

  // The plugin's own refusal names the file too.
  const auto throwing = dir.path() / "throwing.json";
  WriteFile(throwing, "{}");
  error = ErrorOf<std::runtime_error>([&] { LoadRobotPluginFromFiles(kThrowing, throwing); });
  EXPECT_THAT(error, AllOf(HasSubstr(throwing.string()), HasSubstr("connection refused")));

  const auto good = dir.path() / "good.json";
  WriteFile(good, R"({"driver": "from_file"})");
  EXPECT_EQ(LoadRobotPluginFromFiles(kTrivial, good)->info().driver, "from_file");
  EXPECT_EQ(LoadRobotPluginFromFiles(kTrivial, "")->info().driver, "point");
}

TEST(PluginLoader, WriteErrorTruncatesAndTerminates) {
  char buffer[8];
  std::fill(std::begin(buffer), std::end(buffer), 'z');
  plugin::WriteError("0123456789", buffer, sizeof buffer);
  EXPECT_STREQ(buffer, "0123456");
  plugin::WriteError("ok", buffer, sizeof buffer);
  EXPECT_STREQ(buffer, "ok");
  plugin::WriteError("ignored", nullptr, 0);  // no buffer: nothing written, no crash
  plugin::WriteError(nullptr, buffer, sizeof buffer);
  EXPECT_STREQ(buffer, "");
}

#ifdef RARBOT_SIM_ROBOT_PLUGIN
const char* const kSim = RARBOT_SIM_ROBOT_PLUGIN;

// Names of the dynamic symbols `library` defines (nm -D --defined-only), or empty without nm.
std::set<std::string> ExportedSymbols(const std::string& library) {
  std::set<std::string> names;
  FILE* pipe = popen(("nm -D --defined-only '" + library + "' 2>/dev/null").c_str(), "r");
  if (!pipe) return names;
  char line[4096];
  while (std::fgets(line, sizeof line, pipe)) {
    std::istringstream fields(line);
    std::string a, b, c;
    fields >> a >> b >> c;
    names.insert(c.empty() ? b : c);  // "ADDR TYPE NAME"
  }
  pclose(pipe);
  return names;
}

TEST(SimRobotPlugin, ExportsOnlyTheFactorySymbols) {
  const std::set<std::string> names = ExportedSymbols(kSim);
  if (names.empty()) GTEST_SKIP() << "nm is not available";
  EXPECT_EQ(names, (std::set<std::string>{"rarbot_robot_abi_version", "rarbot_robot_create",
                                          "rarbot_robot_destroy"}));
}

TEST(SimRobotPlugin, ObservesMovesAndJudgesEpisodes) {
  std::shared_ptr<Robot> robot = LoadRobotPlugin(kSim, R"({"object": "mug_train_0", "seed": 3})");
  const RobotInfo info = robot->info();
  EXPECT_EQ(info.driver, "sim");
  EXPECT_TRUE(info.Has("episode_control"));
  ASSERT_TRUE(info.workspace_min && info.workspace_max);

  const RgbdImage image = robot->observe();
  EXPECT_EQ(image.height, 128);  // the world config's wrist camera
  EXPECT_EQ(image.width, 128);
  EXPECT_EQ(image.height, info.image_height);
  EXPECT_EQ(image.width, info.image_width);
  EXPECT_NO_THROW(CheckObservation(image, "sim plugin observe"));  // finite depths >= 0
  for (float d : image.depth) ASSERT_TRUE(std::isfinite(d));

  const Pose4 before = robot->ee_pose();
  ASSERT_TRUE(ValidatePose4(before, "ee_pose").ok);
  const MoveResult moved = robot->move_by({0.04, 0.0, -0.05, 0.0});
  ASSERT_TRUE(moved.ok) << moved.reason;
  const Pose4 after = robot->ee_pose();
  EXPECT_NEAR(after.x - before.x, 0.04 * std::cos(before.theta), 5e-3);
  EXPECT_NEAR(after.y - before.y, 0.04 * std::sin(before.theta), 5e-3);
  EXPECT_NEAR(after.z - before.z, -0.05, 5e-3);

  EpisodeControl* control = robot->episode_control();
  ASSERT_NE(control, nullptr);
  control->ResetEpisode(7);
  const Pose4 reset = robot->ee_pose();
  EXPECT_NEAR(reset.x, before.x, 5e-3);  // back at the start pose
  EXPECT_NEAR(reset.z, before.z, 5e-3);
  const TaskOutcome outcome = control->JudgeEpisode(false, 0.0);
  EXPECT_FALSE(outcome.success);  // nothing was grasped
  EXPECT_EQ(outcome.object, "mug_train_0");
  EXPECT_FALSE(outcome.task.empty());
  robot->stop();  // never throws
}

TEST(SimRobotPlugin, UserObjectSpecAndTwoRobotsAndReloading) {
  rarbot::testing::TempDir dir;
  WriteFile(dir.path() / "can.xml",
            R"(<geom name="body" type="cylinder" size="0.03 0.05" pos="0 0 0.05"/>)");
  WriteFile(dir.path() / "can.json",
            R"({"name": "my_can", "class": "can", "task": "grasp", "params": {"grasp_z": 0.06},
                "mjcf": "can.xml", "rotational_symmetry": 0})");
  const auto config = dir.path() / "robot.json";
  WriteFile(config, R"({"object_spec": ")" + (dir.path() / "can.json").string() + R"("})");
  std::shared_ptr<Robot> a = LoadRobotPluginFromFiles(kSim, config);
  std::shared_ptr<Robot> b = LoadRobotPlugin(kSim, R"({"object": "mug_train_0"})");
  ASSERT_NE(a->episode_control(), nullptr);
  EXPECT_EQ(a->episode_control()->JudgeEpisode(false, 0.0).object, "my_can");
  ASSERT_TRUE(b->move_by({0.0, 0.0, -0.05, 0.0}).ok);
  EXPECT_NO_THROW(CheckObservation(a->observe(), "sim plugin a"));
  EXPECT_NO_THROW(CheckObservation(b->observe(), "sim plugin b"));
  a.reset();
  b.reset();
  // Loaded again in the same process, after its last robot went (MuJoCo and GL still set up).
  std::shared_ptr<Robot> c = LoadRobotPlugin(kSim, R"({"object": "mug_train_0", "seed": 1})");
  EXPECT_NO_THROW(CheckObservation(c->observe(), "sim plugin c"));

  const std::string error = ErrorOf<std::runtime_error>([&] {
    LoadRobotPlugin(kSim, R"({"object_spec": ")" + (dir.path() / "none.json").string() + R"("})");
  });
  EXPECT_THAT(error, AllOf(HasSubstr(kSim), HasSubstr("none.json")));
}

TEST(SimRobotPlugin, ConfigErrorsNameTheKey) {
  std::string error = ErrorOf<std::runtime_error>(
      [] { LoadRobotPlugin(kSim, R"({"object": "mug_train_0", "colour": "red"})"); });
  EXPECT_THAT(error, AllOf(HasSubstr(kSim), HasSubstr("unknown key \"colour\""),
                           HasSubstr("object_spec"), HasSubstr("catalog_seed")));

  error = ErrorOf<std::runtime_error>([] { LoadRobotPlugin(kSim, R"({"seed": 1})"); });
  EXPECT_THAT(error, AllOf(HasSubstr("missing \"object\""), HasSubstr("object_spec")));

  error = ErrorOf<std::runtime_error>(
      [] { LoadRobotPlugin(kSim, R"({"object": "mug_train_0", "seed": -1})"); });
  EXPECT_THAT(error, AllOf(HasSubstr("\"seed\""), HasSubstr("integer >= 0")));

  error =
      ErrorOf<std::runtime_error>([] { LoadRobotPlugin(kSim, R"({"object": "no_such_mug"})"); });
  EXPECT_THAT(error, HasSubstr("no_such_mug"));

  error = ErrorOf<std::runtime_error>(
      [] { LoadRobotPlugin(kSim, R"({"object": "mug_train_0", "gl_backend": "glx"})"); });
  EXPECT_THAT(error, HasSubstr("glx"));
}
#endif

}  // namespace
}  // namespace rarbot
