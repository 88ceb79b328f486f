// Test plugin: a minimal working driver (a point that moves where it is told) made with
// RARBOT_DEFINE_ROBOT_PLUGIN, plus counters the test reads through its own dlopen handle to see
// that rarbot_robot_destroy ran when the last shared_ptr went.
#include <atomic>
#include <memory>
#include <string>

#include "rarbot/robot_plugin.h"

namespace {

std::atomic<int> created{0};
std::atomic<int> destroyed{0};

class PointRobot final : public rarbot::Robot {
 public:
  explicit PointRobot(std::string driver) : driver_(std::move(driver)) { ++created; }
  ~PointRobot() override { ++destroyed; }
  rarbot::RobotInfo info() override {
    rarbot::RobotInfo info;
    info.driver = driver_;
    info.image_height = 4;
    info.image_width = 6;
    return info;
  }
  rarbot::RgbdImage observe() override {
    rarbot::RgbdImage image(4, 6);
    for (float& d : image.depth) d = 0.5f;
    return image;
  }
  rarbot::Pose4 ee_pose() override { return pose_; }
  rarbot::MoveResult move_to(const rarbot::Pose4& target) override {
    if (rarbot::MoveResult valid = rarbot::ValidatePose4(target, "move_to target"); !valid.ok)
      return valid;
    pose_ = target;
    return rarbot::MoveResult::Ok();
  }
  rarbot::MoveResult apply_twist(const rarbot::Twist&, double) override {
    return rarbot::MoveResult::Fail("point robot: no twists");
  }
  void set_gripper(double) override {}
  void stop() override {}

 private:
  std::string driver_;
  rarbot::Pose4 pose_{0.1, 0.2, 0.3, 0.0};
};

std::unique_ptr<rarbot::Robot> MakePointRobot(const nlohmann::json& config) {
  return std::make_unique<PointRobot>(config.value("driver", std::string("point")));
}

}  // namespace

RARBOT_DEFINE_ROBOT_PLUGIN(MakePointRobot);

extern "C" RARBOT_PLUGIN_EXPORT int rarbot_test_created_count(void) { return created.load(); }
extern "C" RARBOT_PLUGIN_EXPORT int rarbot_test_destroyed_count(void) { return destroyed.load(); }
