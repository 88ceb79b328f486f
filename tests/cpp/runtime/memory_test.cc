#include "rarbot/runtime/memory.h"

#include <gtest/gtest.h>

#include "test_robot.h"

namespace rarbot::runtime {
namespace {

TEST(Memory, ValidMemoryPasses) { EXPECT_NO_THROW(ValidateMemory(testing::MakeMemory(2))); }

TEST(Memory, InconsistenciesNameTheDemoAndField) {
  auto expect_error = [](Memory m, const std::string& needle) {
    try {
      ValidateMemory(m);
      FAIL() << "expected an error containing " << needle;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  Memory a = testing::MakeMemory(2);
  a.demos[1].trajectory.gripper.pop_back();
  expect_error(std::move(a), "demo_00001: trajectory/twist");
  Memory b = testing::MakeMemory(2);
  b.demos[0].trajectory.gripper[0] = 1.5;
  expect_error(std::move(b), "trajectory/gripper step 0");
  Memory c = testing::MakeMemory(2);
  c.demos[0].bottleneck = RgbdImage(4, 4);
  expect_error(std::move(c), "bottleneck is 4x4");
  Memory d = testing::MakeMemory(1);
  d.demos[0].trajectory.dt = 0;
  expect_error(std::move(d), "dt");
  Memory e;
  expect_error(std::move(e), "no demonstrations");
}

// The first N demos of each object in the buffer's order, wherever the object's demos are.
TEST(Memory, FirstDemosPerObjectKeepsTheBuffersOrder) {
  const std::vector<std::string> ids = {"a", "b", "a", "a", "c", "b"};
  EXPECT_EQ(FirstDemosPerObject(ids, 1),
            (std::vector<bool>{true, true, false, false, true, false}));
  EXPECT_EQ(FirstDemosPerObject(ids, 2), (std::vector<bool>{true, true, true, false, true, true}));
  EXPECT_EQ(FirstDemosPerObject(ids, 0), std::vector<bool>(6, true));
  EXPECT_THROW(FirstDemosPerObject(ids, -1), std::invalid_argument);
}

}  // namespace
}  // namespace rarbot::runtime
