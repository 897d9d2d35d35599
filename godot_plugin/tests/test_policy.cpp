// Core tests for aip::Policy's role rule: a policy trained as one fighter (aip/fighter) drives that
// fighter only. On a fighter-policy fixture of the real arena written by tests/python/tracker_fixture.py
// (fighter.onnx, trained as red; fighter_no_kind.onnx, the same); test_core_cpp.py runs it with
// AIP_TRACKER_DIR and AIP_ARENA_XML set.
#include <gtest/gtest.h>

#include <cstdlib>

#include "core/arena.h"
#include "core/policy.h"

namespace {

std::string env(const char* p_name) {
  const char* v = std::getenv(p_name);
  return v ? v : "";
}

TEST(PolicyRole, APolicyDrivesOnlyTheFighterItWasTrainedAs) {
  if (env("AIP_TRACKER_DIR").empty() || env("AIP_ARENA_XML").empty())
    GTEST_SKIP() << "AIP_TRACKER_DIR / AIP_ARENA_XML not set (run through pytest)";
  std::string error;
  auto arena = aip::Arena::load_file(env("AIP_ARENA_XML"), &error);
  ASSERT_NE(arena, nullptr) << error;
  auto red = aip::Policy::load(env("AIP_TRACKER_DIR") + "/fighter.onnx", arena->contract(), &error);
  ASSERT_NE(red, nullptr) << error;
  EXPECT_EQ(red->role(), "red");
  EXPECT_TRUE(red->fits("red", &error)) << error;
  EXPECT_FALSE(red->fits("blue", &error));
  EXPECT_NE(error.find("refused for fighter 'blue': it was trained as red (aip/fighter = red): give it to the red fighter"),
            std::string::npos)
      << error;
  EXPECT_NE(error.find("fighter.onnx"), std::string::npos) << error;
}

}  // namespace
