// The gRPC client's own checks, without a server: URLs, options, and a server that is not
// there. The round trips against the real server (rarbot robot serve) are in
// tests/python/test_robot_bridge.py and test_robot_server.py, through the bound client.
#include "rarbot/robot_grpc/grpc_robot.h"

#include <gtest/gtest.h>

#include <chrono>
#include <stdexcept>
#include <string>

namespace rarbot {
namespace {

TEST(GrpcRobot, UrlGivesTheAddressOrANamedError) {
  EXPECT_EQ(GrpcAddressFromUrl("grpc://127.0.0.1:50051"), "127.0.0.1:50051");
  EXPECT_EQ(GrpcAddressFromUrl("grpc://[::1]:7000"), "[::1]:7000");
  for (const char* bad :
       {"127.0.0.1:50051", "grpc://", "grpc://host", "grpc://host:", "tcp://a:1"}) {
    try {
      GrpcAddressFromUrl(bad);
      ADD_FAILURE() << bad << " was accepted";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(bad), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("grpc://HOST:PORT"), std::string::npos) << e.what();
    }
  }
}

TEST(GrpcRobot, OptionsAreValidatedNamingTheField) {
  EXPECT_NO_THROW(ValidateGrpcRobotOptions({}));
  GrpcRobotOptions o;
  o.observe_deadline_s = 0;
  try {
    ValidateGrpcRobotOptions(o);
    FAIL() << "a zero deadline was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("observe_deadline_s"), std::string::npos) << e.what();
  }
  o = {};
  o.heartbeat_ms = -1;
  EXPECT_THROW(ValidateGrpcRobotOptions(o), std::invalid_argument);
}

// Port 9 (discard) on loopback has no rarbot server: the constructor fails within the connect
// timeout, naming the address, instead of hanging.
TEST(GrpcRobot, NoServerIsANamedErrorWithinTheConnectTimeout) {
  GrpcRobotOptions o;
  o.connect_timeout_s = 0.3;
  const auto t0 = std::chrono::steady_clock::now();
  try {
    GrpcRobot robot("127.0.0.1:9", o);
    FAIL() << "connected to nothing";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("127.0.0.1:9"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("no server answered"), std::string::npos) << e.what();
  }
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 2.0);
}

}  // namespace
}  // namespace rarbot
