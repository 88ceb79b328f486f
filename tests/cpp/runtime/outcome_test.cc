#include "rarbot/runtime/outcome.h"

#include <gtest/gtest.h>

#include <set>
#include <string>

namespace rarbot::runtime {
namespace {

TEST(Outcome, NamesAreUniqueAndRoundTrip) {
  std::set<std::string> names;
  for (int i = 0; i <= static_cast<int>(Outcome::kEmptyTrajectory); ++i) {
    const auto o = static_cast<Outcome>(i);
    const std::string name(OutcomeName(o));
    EXPECT_NE(name, "unknown");
    EXPECT_TRUE(names.insert(name).second) << name;
    EXPECT_EQ(OutcomeFromName(name), o);
  }
  EXPECT_THROW(OutcomeFromName("crashed"), std::invalid_argument);
  EXPECT_TRUE(Status::Ok(Outcome::kAligned).ok());
  EXPECT_FALSE(Status::Fail(Outcome::kWatchdog, "x").ok());
}

}  // namespace
}  // namespace rarbot::runtime
