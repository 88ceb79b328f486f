// GrpcRobot: a rarbot::Robot whose driver runs in another process, reached through the
// rarbot.robot.v1 gRPC service (proto/rarbot/robot/v1/robot.proto; the Python server
// rarbot.robots.serve turns any driver into one). Every call has a deadline; a failed or late
// call becomes a MoveResult failure (motions) or an exception (queries) naming the method and
// the gRPC status, and a late one is marked timed out so the runtime ends the episode as a
// watchdog stop. A heartbeat thread keeps the server's dead-man from stopping the arm while this
// client lives; a client that dies leaves the server to stop the arm.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include "rarbot/robot.h"

namespace grpc {
class Status;
}  // namespace grpc

namespace rarbot {

inline constexpr std::uint32_t kRobotProtocolMajor = 1;
inline constexpr std::uint32_t kRobotProtocolMinor = 3;

struct GrpcRobotOptions {
  double connect_timeout_s = 5.0;    // the channel must be ready (and Info answered) within this
  double query_deadline_s = 2.0;     // Info, EePose, Now, SetGripper, Stop, Heartbeat, Connect
  double observe_deadline_s = 5.0;   // Observe
  double motion_deadline_s = 60.0;   // MoveTo, MoveBy (blocking motions)
  double twist_margin_s = 1.0;       // ApplyTwist: dt + this
  double episode_deadline_s = 60.0;  // SimControl Reset / TaskOutcome (the verdict runs physics)
  // Heartbeat period; 0: a quarter of the server's dead-man period (at least 10 ms).
  int heartbeat_ms = 0;
  int max_message_bytes = 64 << 20;  // largest reply accepted (an Observe of 1280x720 is 6.4 MB)
};

// Throws std::invalid_argument naming the field.
void ValidateGrpcRobotOptions(const GrpcRobotOptions& options);

// "grpc://HOST:PORT" -> "HOST:PORT"; throws std::invalid_argument naming the URL otherwise.
std::string GrpcAddressFromUrl(std::string_view url);

class GrpcRobot final : public Robot, public EpisodeControl, public TeachControl {
 public:
  // Connects: waits for the channel, asks Info and refuses a server of another major protocol
  // version (naming both) or one that does not answer (naming the address).
  explicit GrpcRobot(std::string address, GrpcRobotOptions options = {});
  ~GrpcRobot() override;
  GrpcRobot(const GrpcRobot&) = delete;
  GrpcRobot& operator=(const GrpcRobot&) = delete;

  void connect() override;
  void disconnect() override;
  RobotInfo info() override;
  EpisodeControl* episode_control() override;
  // The server's teach mode, when its Info lists "teach_mode" (protocol 1.1).
  TeachControl* teach_control() override;
  void SetTeachMode(bool on) override;
  bool TeachMode() override { return teach_mode_.load(); }
  TeachSample ReadTeach() override;
  RgbdImage observe() override;
  Pose4 ee_pose() override;
  MoveResult move_to(const Pose4& target_world) override;
  MoveResult move_by(const Pose4& displacement_ee) override;
  MoveResult apply_twist(const Twist& twist_ee, double dt) override;
  void set_gripper(double command) override;
  // The server's sensed gripper state when its Info lists "gripper_state" (protocol 1.2);
  // unknown otherwise. A reply that is not finite where it must be throws, naming the field.
  GripperState gripper_state() override;
  void stop() override;  // never throws
  double now() override;

  void ResetEpisode(std::uint64_t seed) override;
  TaskOutcome JudgeEpisode(bool settle, double settle_s) override;

  // Streamed replay (client-streaming StreamTwists): the server applies each twist for dt in
  // order; one reply at the end with the first failure. `applied` gets how many were applied.
  MoveResult StreamTwists(const std::vector<Twist>& twists, double dt, int* applied = nullptr);

  const std::string& address() const { return address_; }
  // The Info of the connection (asked once, when connecting).
  const RobotInfo& connected_info() const { return info_; }
  // Non-empty once a call found the server unreachable (UNAVAILABLE): the arm is lost.
  std::string connection_error() const;
  // Heartbeats sent so far (tests and benchmarks).
  long heartbeats() const { return heartbeats_.load(); }

 private:
  struct Stubs;
  struct CallFailure {
    std::string text;  // the method, the address and the gRPC status or version mismatch
    bool timed_out = false;
  };
  void HeartbeatLoop();
  void NoteTransportFailure(const std::string& why);
  // Empty when the call succeeded; otherwise its failure, named: the gRPC status, or a reply of
  // another major protocol version. A server found unreachable is noted (connection_error()).
  // Every call goes through here, so all report and record failures alike.
  template <typename Reply>
  std::optional<CallFailure> Failure(const char* method, const grpc::Status& status,
                                     const Reply& reply);

  std::string address_;
  GrpcRobotOptions options_;
  std::unique_ptr<Stubs> stubs_;
  RobotInfo info_;
  int deadman_ms_ = 0;
  mutable std::mutex mutex_;
  std::string connection_error_;
  std::atomic<long> heartbeats_{0};
  std::atomic<bool> teach_mode_{false};
  std::mutex heartbeat_mutex_;
  std::condition_variable heartbeat_wake_;
  bool heartbeat_stop_ = false;
  std::thread heartbeat_;
};

}  // namespace rarbot
