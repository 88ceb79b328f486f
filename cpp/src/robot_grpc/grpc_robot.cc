// GrpcRobot: rarbot::Robot over the rarbot.robot.v1 service. Each method is one unary call with
// its deadline (StreamTwists the one client stream); replies are checked for the protocol
// version and for consistent payloads before anything reaches the runtime.
#include "rarbot/robot_grpc/grpc_robot.h"

#include <grpcpp/grpcpp.h>

#include <chrono>
#include <cmath>
#include <cstring>
#include <stdexcept>

#include "rarbot/robot/v1/robot.grpc.pb.h"

namespace rarbot {
namespace pb = ::rarbot::robot::v1;

struct GrpcRobot::Stubs {
  std::shared_ptr<grpc::Channel> channel;
  std::unique_ptr<pb::Robot::Stub> robot;
  std::unique_ptr<pb::SimControl::Stub> sim;
};

namespace {

using Clock = std::chrono::system_clock;

void Deadline(grpc::ClientContext& context, double seconds) {
  context.set_deadline(Clock::now() +
                       std::chrono::microseconds(static_cast<long long>(seconds * 1e6)));
}

std::string StatusText(const grpc::Status& s) {
  static const char* names[] = {"OK",
                                "CANCELLED",
                                "UNKNOWN",
                                "INVALID_ARGUMENT",
                                "DEADLINE_EXCEEDED",
                                "NOT_FOUND",
                                "ALREADY_EXISTS",
                                "PERMISSION_DENIED",
                                "RESOURCE_EXHAUSTED",
                                "FAILED_PRECONDITION",
                                "ABORTED",
                                "OUT_OF_RANGE",
                                "UNIMPLEMENTED",
                                "INTERNAL",
                                "UNAVAILABLE",
                                "DATA_LOSS",
                                "UNAUTHENTICATED"};
  const int code = static_cast<int>(s.error_code());
  const std::string name = code >= 0 && code <= 16 ? names[code] : std::to_string(code);
  return name + (s.error_message().empty() ? "" : ": " + s.error_message());
}

pb::Pose4 ToProto(const Pose4& p) {
  pb::Pose4 out;
  out.set_x(p.x);
  out.set_y(p.y);
  out.set_z(p.z);
  out.set_theta(p.theta);
  return out;
}

Pose4 FromProto(const pb::Pose4& p) { return {p.x(), p.y(), p.z(), p.theta()}; }

pb::Twist ToProto(const Twist& t) {
  pb::Twist out;
  out.set_vx(t.v.x());
  out.set_vy(t.v.y());
  out.set_vz(t.v.z());
  out.set_wx(t.w.x());
  out.set_wy(t.w.y());
  out.set_wz(t.w.z());
  return out;
}

Twist FromProto(const pb::Twist& t) {
  return {Vec3(t.vx(), t.vy(), t.vz()), Vec3(t.wx(), t.wy(), t.wz())};
}

Vec3 FromProto(const pb::Vec3& v) { return {v.x(), v.y(), v.z()}; }

MoveResult FromProto(const pb::MoveResult& r) {
  MoveResult out{r.ok(), r.reason()};
  if (r.has_executed_pose()) out.executed_pose = FromProto(r.executed_pose());
  if (r.has_executed_twist()) out.executed_twist = FromProto(r.executed_twist());
  return out;
}

}  // namespace

void ValidateGrpcRobotOptions(const GrpcRobotOptions& o) {
  auto check = [](bool ok, const char* field, double v) {
    if (!ok)
      throw std::invalid_argument(std::string("GrpcRobotOptions.") + field + " = " +
                                  std::to_string(v) + " (expected > 0)");
  };
  check(o.connect_timeout_s > 0, "connect_timeout_s", o.connect_timeout_s);
  check(o.query_deadline_s > 0, "query_deadline_s", o.query_deadline_s);
  check(o.observe_deadline_s > 0, "observe_deadline_s", o.observe_deadline_s);
  check(o.motion_deadline_s > 0, "motion_deadline_s", o.motion_deadline_s);
  check(o.twist_margin_s > 0, "twist_margin_s", o.twist_margin_s);
  check(o.episode_deadline_s > 0, "episode_deadline_s", o.episode_deadline_s);
  check(o.max_message_bytes > 0, "max_message_bytes", o.max_message_bytes);
  if (o.heartbeat_ms < 0)
    throw std::invalid_argument(
        "GrpcRobotOptions.heartbeat_ms = " + std::to_string(o.heartbeat_ms) + " (expected >= 0)");
}

std::string GrpcAddressFromUrl(std::string_view url) {
  constexpr std::string_view scheme = "grpc://";
  if (url.substr(0, scheme.size()) != scheme || url.size() == scheme.size())
    throw std::invalid_argument("robot URL '" + std::string(url) +
                                "': expected grpc://HOST:PORT (e.g. grpc://127.0.0.1:50051)");
  const std::string address(url.substr(scheme.size()));
  const auto colon = address.rfind(':');
  if (colon == std::string::npos || colon + 1 == address.size() || colon == 0)
    throw std::invalid_argument("robot URL '" + std::string(url) +
                                "': expected grpc://HOST:PORT with a port");
  return address;
}

GrpcRobot::GrpcRobot(std::string address, GrpcRobotOptions options)
    : address_(std::move(address)), options_(options), stubs_(std::make_unique<Stubs>()) {
  ValidateGrpcRobotOptions(options_);
  grpc::ChannelArguments args;
  args.SetMaxReceiveMessageSize(options_.max_message_bytes);
  args.SetMaxSendMessageSize(options_.max_message_bytes);
  // Fail fast when the server is gone instead of waiting for reconnection inside the deadline.
  args.SetInt(GRPC_ARG_INITIAL_RECONNECT_BACKOFF_MS, 100);
  args.SetInt(GRPC_ARG_MAX_RECONNECT_BACKOFF_MS, 500);
  stubs_->channel = grpc::CreateCustomChannel(address_, grpc::InsecureChannelCredentials(), args);
  const auto connect_by =
      Clock::now() +
      std::chrono::microseconds(static_cast<long long>(options_.connect_timeout_s * 1e6));
  if (!stubs_->channel->WaitForConnected(connect_by))
    throw std::runtime_error("gRPC robot at " + address_ + ": no server answered within " +
                             std::to_string(options_.connect_timeout_s) +
                             " s (is `rarbot robot serve` running there?)");
  stubs_->robot = pb::Robot::NewStub(stubs_->channel);
  stubs_->sim = pb::SimControl::NewStub(stubs_->channel);
  info_ = info();  // checks the protocol version; reads the dead-man period
  const int period = options_.heartbeat_ms > 0
                         ? options_.heartbeat_ms
                         : std::max(10, deadman_ms_ > 0 ? deadman_ms_ / 4 : 50);
  options_.heartbeat_ms = period;
  heartbeat_ = std::thread([this] { HeartbeatLoop(); });
}

GrpcRobot::~GrpcRobot() {
  {
    std::lock_guard<std::mutex> lock(heartbeat_mutex_);
    heartbeat_stop_ = true;
  }
  heartbeat_wake_.notify_all();
  if (heartbeat_.joinable()) heartbeat_.join();
}

std::string GrpcRobot::connection_error() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return connection_error_;
}

void GrpcRobot::NoteTransportFailure(const std::string& why) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (connection_error_.empty()) connection_error_ = why;
}

void GrpcRobot::HeartbeatLoop() {
  std::unique_lock<std::mutex> lock(heartbeat_mutex_);
  while (!heartbeat_stop_) {
    lock.unlock();
    grpc::ClientContext context;
    Deadline(context, options_.query_deadline_s);
    pb::Empty request;
    pb::StatusReply reply;
    if (stubs_->robot->Heartbeat(&context, request, &reply).ok()) ++heartbeats_;
    lock.lock();
    heartbeat_wake_.wait_for(lock, std::chrono::milliseconds(options_.heartbeat_ms),
                             [this] { return heartbeat_stop_; });
  }
}

template <typename Reply>
std::optional<GrpcRobot::CallFailure> GrpcRobot::Failure(const char* method,
                                                         const grpc::Status& status,
                                                         const Reply& reply) {
  if (!status.ok()) {
    CallFailure f{
        "gRPC Robot." + std::string(method) + " to " + address_ + " failed: " + StatusText(status),
        status.error_code() == grpc::StatusCode::DEADLINE_EXCEEDED};
    if (status.error_code() == grpc::StatusCode::UNAVAILABLE) NoteTransportFailure(f.text);
    return f;
  }
  const auto& v = reply.version();
  if (v.major() == kRobotProtocolMajor) return std::nullopt;
  return CallFailure{"gRPC robot at " + address_ + " speaks rarbot.robot protocol " +
                     std::to_string(v.major()) + "." + std::to_string(v.minor()) + " (reply to " +
                     method + "), this client speaks " + std::to_string(kRobotProtocolMajor) + "." +
                     std::to_string(kRobotProtocolMinor) + ": major versions differ"};
}

namespace {

// A failed query throws; a late one throws RobotCallTimeout so the runtime ends the episode as a
// watchdog stop.
[[noreturn]] void ThrowQueryFailure(const std::string& text, bool timed_out) {
  if (timed_out) throw RobotCallTimeout(text);
  throw std::runtime_error(text);
}

// A failed motion is a refusal; a late one a timeout (the runtime's watchdog stop).
MoveResult MotionFailure(const std::string& text, bool timed_out) {
  return timed_out ? MoveResult::Timeout(text) : MoveResult::Fail(text);
}

}  // namespace

// One unary query: its deadline, then Failure() (throws on failure).
#define RARBOT_GRPC_QUERY(method, request, reply, deadline)                                 \
  do {                                                                                      \
    grpc::ClientContext context;                                                            \
    Deadline(context, deadline);                                                            \
    if (auto f = Failure(#method, stubs_->robot->method(&context, request, &reply), reply)) \
      ThrowQueryFailure(f->text, f->timed_out);                                             \
  } while (0)

RobotInfo GrpcRobot::info() {
  pb::Empty request;
  pb::InfoReply reply;
  RARBOT_GRPC_QUERY(Info, request, reply, options_.query_deadline_s);
  RobotInfo info;
  info.driver = reply.driver();
  info.image_height = reply.image_height();
  info.image_width = reply.image_width();
  if (reply.has_camera()) {
    const auto& c = reply.camera();
    info.camera = CameraModel{c.height(), c.width(), c.fx(),         c.fy(),
                              c.cx(),     c.cy(),    c.offset_x_m(), c.offset_y_m()};
    ValidateCameraModel(*info.camera, "gRPC Robot.Info from " + address_);
  }
  info.depth_unit_m = reply.depth_unit_m() > 0 ? reply.depth_unit_m() : 1.0;
  if (reply.has_workspace_min() && reply.has_workspace_max()) {
    info.workspace_min = FromProto(reply.workspace_min());
    info.workspace_max = FromProto(reply.workspace_max());
  }
  info.max_linear_speed = reply.max_linear_speed();
  info.max_angular_speed = reply.max_angular_speed();
  info.max_linear_accel = reply.max_linear_accel();
  info.max_yaw_turn = reply.max_yaw_turn();  // a server before 1.3 sends none: 0, not stated
  info.capabilities.assign(reply.capabilities().begin(), reply.capabilities().end());
  deadman_ms_ = reply.deadman_ms();
  return info;
}

void GrpcRobot::connect() {
  pb::Empty request;
  pb::StatusReply reply;
  RARBOT_GRPC_QUERY(Connect, request, reply, options_.motion_deadline_s);
}

void GrpcRobot::disconnect() {
  pb::Empty request;
  pb::StatusReply reply;
  RARBOT_GRPC_QUERY(Disconnect, request, reply, options_.motion_deadline_s);
}

EpisodeControl* GrpcRobot::episode_control() {
  return info_.Has("episode_control") ? this : nullptr;
}

RgbdImage GrpcRobot::observe() {
  pb::Empty request;
  pb::ObserveReply reply;
  RARBOT_GRPC_QUERY(Observe, request, reply, options_.observe_deadline_s);
  const std::string where = "gRPC Robot.Observe from " + address_;
  if (reply.height() <= 0 || reply.width() <= 0)
    throw std::invalid_argument(where + ": image is " + std::to_string(reply.height()) + "x" +
                                std::to_string(reply.width()) + " (expected a non-empty image)");
  const std::size_t pixels = static_cast<std::size_t>(reply.height()) * reply.width();
  if (reply.rgb().size() != pixels * 3)
    throw std::invalid_argument(where + ": rgb holds " + std::to_string(reply.rgb().size()) +
                                " bytes, expected height*width*3 = " + std::to_string(pixels * 3));
  if (reply.depth().size() != pixels * sizeof(float))
    throw std::invalid_argument(where + ": depth holds " + std::to_string(reply.depth().size()) +
                                " bytes, expected height*width*4 = " +
                                std::to_string(pixels * sizeof(float)) + " (float32 metres)");
  RgbdImage image(reply.height(), reply.width());
  std::memcpy(image.rgb.data(), reply.rgb().data(), image.rgb.size());
  std::memcpy(image.depth.data(), reply.depth().data(), reply.depth().size());  // little-endian
  CheckObservation(image, where);
  return image;
}

Pose4 GrpcRobot::ee_pose() {
  pb::Empty request;
  pb::PoseReply reply;
  RARBOT_GRPC_QUERY(EePose, request, reply, options_.query_deadline_s);
  return FromProto(reply.pose());
}

double GrpcRobot::now() {
  pb::Empty request;
  pb::NowReply reply;
  RARBOT_GRPC_QUERY(Now, request, reply, options_.query_deadline_s);
  return reply.robot_time_s();
}

void GrpcRobot::set_gripper(double command) {
  pb::GripperRequest request;
  request.set_command(command);
  pb::StatusReply reply;
  RARBOT_GRPC_QUERY(SetGripper, request, reply, options_.motion_deadline_s);
}

GripperState GrpcRobot::gripper_state() {
  if (!info_.Has("gripper_state")) return {};
  pb::Empty request;
  pb::GripperStateReply reply;
  RARBOT_GRPC_QUERY(GripperState, request, reply, options_.query_deadline_s);
  GripperState out;
  out.known = true;
  out.holding = reply.holding();
  out.width_m = reply.width_m();  // NaN: not measured
  if (std::isinf(out.width_m) || out.width_m < 0)
    throw std::invalid_argument("gRPC Robot.GripperState from " + address_ +
                                ": width_m: expected >= 0 metres or NaN, got " +
                                std::to_string(out.width_m));
  return out;
}

TeachControl* GrpcRobot::teach_control() { return info_.Has("teach_mode") ? this : nullptr; }

void GrpcRobot::SetTeachMode(bool on) {
  pb::TeachModeRequest request;
  request.set_on(on);
  pb::StatusReply reply;
  RARBOT_GRPC_QUERY(SetTeachMode, request, reply, options_.motion_deadline_s);
  teach_mode_.store(on);
}

TeachSample GrpcRobot::ReadTeach() {
  pb::Empty request;
  pb::TeachReply reply;
  RARBOT_GRPC_QUERY(ReadTeach, request, reply, options_.query_deadline_s);
  const pb::Transform& t = reply.pose_world();
  const Eigen::Quaterniond q(t.qw(), t.qx(), t.qy(), t.qz());
  const std::string where = "gRPC Robot.ReadTeach from " + address_;
  if (!reply.has_pose_world() || !std::isfinite(q.norm()) || std::abs(q.norm() - 1) > 1e-6)
    throw std::invalid_argument(
        where + ": pose_world: expected a unit quaternion, got |q| = " + std::to_string(q.norm()));
  TeachSample out;
  out.pose_world.linear() = q.toRotationMatrix();
  out.pose_world.translation() = Vec3(t.x(), t.y(), t.z());
  if (!out.pose_world.matrix().allFinite())
    throw std::invalid_argument(where + ": pose_world: expected finite values");
  out.gripper = reply.gripper();
  out.robot_time_s = reply.robot_time_s();
  out.button = reply.button();
  return out;
}

#undef RARBOT_GRPC_QUERY

// One unary motion: its deadline, then Failure() (a failed or late call is a MoveResult).
#define RARBOT_GRPC_MOTION(method, request, deadline)                                       \
  do {                                                                                      \
    grpc::ClientContext context;                                                            \
    Deadline(context, deadline);                                                            \
    pb::MoveReply reply;                                                                    \
    if (auto f = Failure(#method, stubs_->robot->method(&context, request, &reply), reply)) \
      return MotionFailure(f->text, f->timed_out);                                          \
    return FromProto(reply.result());                                                       \
  } while (0)

MoveResult GrpcRobot::move_to(const Pose4& target_world) {
  if (MoveResult valid = ValidatePose4(target_world, "GrpcRobot::move_to target"); !valid.ok)
    return valid;
  pb::MoveToRequest request;
  *request.mutable_target_world() = ToProto(target_world);
  RARBOT_GRPC_MOTION(MoveTo, request, options_.motion_deadline_s);
}

MoveResult GrpcRobot::move_by(const Pose4& displacement_ee) {
  if (MoveResult valid = ValidatePose4(displacement_ee, "GrpcRobot::move_by displacement");
      !valid.ok)
    return valid;
  pb::MoveByRequest request;
  *request.mutable_displacement_ee() = ToProto(displacement_ee);
  RARBOT_GRPC_MOTION(MoveBy, request, options_.motion_deadline_s);
}

MoveResult GrpcRobot::apply_twist(const Twist& twist_ee, double dt) {
  if (!twist_ee.ToVector().allFinite() || !std::isfinite(dt) || dt < 0)
    return MoveResult::Fail("GrpcRobot::apply_twist: expected a finite twist and dt >= 0, got dt " +
                            std::to_string(dt));
  pb::TwistRequest request;
  *request.mutable_twist_ee() = ToProto(twist_ee);
  request.set_dt(dt);
  RARBOT_GRPC_MOTION(ApplyTwist, request, dt + options_.twist_margin_s);
}

#undef RARBOT_GRPC_MOTION

void GrpcRobot::stop() {
  try {
    grpc::ClientContext context;
    Deadline(context, options_.query_deadline_s);
    pb::Empty request;
    pb::StatusReply reply;
    const grpc::Status status = stubs_->robot->Stop(&context, request, &reply);
    // Any failed Stop counts as the arm lost (the server's dead-man is then what stops it).
    if (!status.ok()) NoteTransportFailure(Failure("Stop", status, reply)->text);
  } catch (...) {  // stop() never throws: the server's dead-man stops an arm it cannot reach
  }
}

MoveResult GrpcRobot::StreamTwists(const std::vector<Twist>& twists, double dt, int* applied) {
  if (applied) *applied = 0;
  grpc::ClientContext context;
  Deadline(context, static_cast<double>(twists.size()) * dt + options_.twist_margin_s);
  pb::StreamTwistsReply reply;
  auto writer = stubs_->robot->StreamTwists(&context, &reply);
  for (const Twist& t : twists) {
    pb::TwistRequest request;
    *request.mutable_twist_ee() = ToProto(t);
    request.set_dt(dt);
    if (!writer->Write(request)) break;  // the server ended the stream (a failure): see Finish
  }
  writer->WritesDone();
  if (auto f = Failure("StreamTwists", writer->Finish(), reply))
    return MotionFailure(f->text, f->timed_out);
  if (applied) *applied = reply.applied();
  return FromProto(reply.result());
}

void GrpcRobot::ResetEpisode(std::uint64_t seed) {
  grpc::ClientContext context;
  Deadline(context, options_.episode_deadline_s);
  pb::ResetRequest request;
  request.set_seed(seed);
  pb::StatusReply reply;
  if (auto f = Failure("SimControl.Reset", stubs_->sim->Reset(&context, request, &reply), reply))
    throw std::runtime_error(f->text);
}

TaskOutcome GrpcRobot::JudgeEpisode(bool settle, double settle_s) {
  grpc::ClientContext context;
  Deadline(context, options_.episode_deadline_s);
  pb::JudgeRequest request;
  request.set_settle(settle);
  request.set_settle_s(settle_s);
  pb::TaskOutcomeReply reply;
  if (auto f = Failure("SimControl.TaskOutcome",
                       stubs_->sim->TaskOutcome(&context, request, &reply), reply))
    throw std::runtime_error(f->text);
  return {reply.success(), reply.progress(), reply.detail(),
          reply.object(),  reply.split(),    reply.task()};
}

}  // namespace rarbot
