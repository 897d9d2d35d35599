// The exported commander (core/commander.h) and the arena's commanded control mode: the exporter's
// logits reproduced by ONNX Runtime in C++, and every wrong model or missing part refused with its
// reason. tests/python/test_commanded_parity.py exports a smoke commander pair and runs this with
// AIP_COMMANDER_DIR (the export), AIP_ARENA_XML, AIP_PUPPET_CLIPS, AIP_TRACKER_ONNX (the shipped
// tracker) and AIP_FIGHTER_ONNX (a fighter policy of the same arena) set.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <map>
#include <memory>
#include <sstream>

#include "core/arena.h"
#include "core/commander.h"
#include "core/policy.h"
#include "core/puppet.h"
#include "core/tracker.h"

namespace {

std::string env(const char* p_name) {
  const char* v = std::getenv(p_name);
  return v ? v : "";
}

bool have_fixtures() {
  return !env("AIP_COMMANDER_DIR").empty() && !env("AIP_ARENA_XML").empty() && !env("AIP_PUPPET_CLIPS").empty() &&
         !env("AIP_TRACKER_ONNX").empty() && !env("AIP_FIGHTER_ONNX").empty();
}

#define SKIP_WITHOUT_FIXTURES()                                                                                          \
  if (!have_fixtures())                                                                                                   \
  GTEST_SKIP() << "AIP_COMMANDER_DIR / AIP_ARENA_XML / AIP_PUPPET_CLIPS / AIP_TRACKER_ONNX / AIP_FIGHTER_ONNX not set " \
                  "(run through pytest)"

bool contains(const std::string& p_text, const std::string& p_part) { return p_text.find(p_part) != std::string::npos; }

TEST(CommanderParity, LogitsAndArgmaxMatchTheExporter) {
  SKIP_WITHOUT_FIXTURES();
  std::string error;
  auto arena = aip::Arena::load_file(env("AIP_ARENA_XML"), &error);
  ASSERT_NE(arena, nullptr) << error;
  const std::string dir = env("AIP_COMMANDER_DIR");
  std::ifstream in(dir + "/parity/commander_states.txt");
  std::string header;
  ASSERT_TRUE(std::getline(in, header)) << dir << "/parity/commander_states.txt missing";
  std::istringstream h(header);
  std::string magic;
  int version = 0, states = 0, fighters = 0, k = 0;
  h >> magic >> version >> states >> fighters >> k;
  ASSERT_EQ(magic, "aip-commander-parity") << header;
  const aip::PolicyContract c = arena->contract();
  double worst = 0;
  int lines = 0;
  std::map<std::string, std::unique_ptr<aip::Commander>> commanders;
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream row(line);
    std::string fighter;
    row >> fighter;
    auto& commander = commanders[fighter];
    if (!commander) commander = aip::Commander::load(dir + "/" + fighter + "_commander.onnx", c, &error);
    ASSERT_NE(commander, nullptr) << error;
    ASSERT_EQ(commander->action_count(), k);
    aip::RawState self, opp;
    auto read = [&](std::vector<float>* r_values, int p_count) {
      r_values->resize(size_t(p_count));
      for (float& v : *r_values) ASSERT_TRUE(bool(row >> v)) << "short line " << lines;
    };
    read(&self.qpos, c.nq), read(&self.qvel, c.nv), read(&self.xpos, 3 * c.nbody);
    read(&opp.qpos, c.nq), read(&opp.qvel, c.nv), read(&opp.xpos, 3 * c.nbody);
    std::vector<double> want(static_cast<size_t>(k));
    for (double& v : want) ASSERT_TRUE(bool(row >> v));
    const int action = commander->decide(self, opp, &error);
    ASSERT_GE(action, 0) << error;
    const std::vector<float>& got = commander->last_logits();
    for (int a = 0; a < k; ++a) worst = std::max(worst, std::fabs(double(got[size_t(a)]) - want[size_t(a)]));
    EXPECT_EQ(action, int(std::max_element(want.begin(), want.end()) - want.begin())) << "line " << lines;
    ++lines;
  }
  ASSERT_EQ(lines, states * fighters);
  std::printf("[ parity ] commander logits, %d states: max |diff| %.3e\n", lines, worst);
  EXPECT_LE(worst, 1e-5);
}

TEST(CommanderModel, ReadsItsCommandsAndRefusesTheOtherKinds) {
  SKIP_WITHOUT_FIXTURES();
  std::string error;
  auto arena = aip::Arena::load_file(env("AIP_ARENA_XML"), &error);
  ASSERT_NE(arena, nullptr) << error;
  const aip::PolicyContract c = arena->contract();
  const std::string red = env("AIP_COMMANDER_DIR") + "/red_commander.onnx";
  auto commander = aip::Commander::load(red, c, &error);
  ASSERT_NE(commander, nullptr) << error;
  EXPECT_EQ(commander->command_of(aip::Commander::kKeep), "");
  const std::vector<std::string> commands = commander->commands();
  ASSERT_EQ(int(commands.size()) + 1, commander->action_count());
  EXPECT_NE(std::find(commands.begin(), commands.end(), "jab"), commands.end());
  EXPECT_EQ(commander->command_of(1), commands[0]);
  EXPECT_EQ(commander->decision_steps(), 2);
  EXPECT_EQ(commander->decimation(), 4);
  EXPECT_TRUE(commander->fits("red", &error));
  EXPECT_FALSE(commander->fits("blue", &error));
  EXPECT_TRUE(contains(error, "commander '" + red + "' refused for fighter 'blue': it was trained as red")) << error;

  // a commander is neither a fighter policy nor a tracker, and the reverse
  EXPECT_EQ(aip::Policy::load(red, c, &error), nullptr);
  EXPECT_TRUE(contains(error, "policy '" + red + "' refused: it is a commander (aip/kind = commander): load it as the policy of a "
                              "fighter in commanded control mode, not as a fighter policy")) << error;
  EXPECT_EQ(aip::Tracker::load(red, c, &error), nullptr);
  EXPECT_TRUE(contains(error, "it is a commander (aip/kind = commander): load it as the policy of a fighter in commanded control "
                              "mode, not its tracker")) << error;
  EXPECT_EQ(aip::Commander::load(env("AIP_TRACKER_ONNX"), c, &error), nullptr);
  EXPECT_TRUE(contains(error, "refused: it is a tracker (aip/kind = tracker): load it as the fighter's tracker")) << error;
  EXPECT_EQ(aip::Commander::load(env("AIP_FIGHTER_ONNX"), c, &error), nullptr);
  EXPECT_TRUE(contains(error, "refused: it is a fighter policy (")) << error;
  EXPECT_TRUE(contains(error, "): load it in policy control mode, not as a commander")) << error;
}

TEST(CommanderModel, RefusesAnUnknownCommitMoves) {
  // AIP_BAD_COMMIT_ONNX: an exported commander whose aip/commit_moves the test rewrote to "yes"
  const std::string bad = env("AIP_BAD_COMMIT_ONNX");
  if (bad.empty() || env("AIP_ARENA_XML").empty()) GTEST_SKIP() << "AIP_BAD_COMMIT_ONNX / AIP_ARENA_XML not set (run through pytest)";
  std::string error;
  auto arena = aip::Arena::load_file(env("AIP_ARENA_XML"), &error);
  ASSERT_NE(arena, nullptr) << error;
  EXPECT_EQ(aip::Commander::load(bad, arena->contract(), &error), nullptr);
  EXPECT_TRUE(contains(error, "metadata aip/commit_moves is 'yes', expected 0 or 1")) << error;
}

TEST(CommandedMode, NeedsCommanderClipsAndTracker) {
  SKIP_WITHOUT_FIXTURES();
  std::string error;
  auto arena = aip::Arena::load_file(env("AIP_ARENA_XML"), &error);
  ASSERT_NE(arena, nullptr) << error;
  const aip::PolicyContract c = arena->contract();
  const int red = arena->fighter_index("red");
  auto clips = aip::load_puppet_clips(env("AIP_PUPPET_CLIPS"), &error);
  ASSERT_NE(clips, nullptr) << error;
  const int nq = int(arena->layout(red).qpos_index.size());

  EXPECT_FALSE(arena->set_mode(red, aip::ControlMode::kCommanded, &error));
  EXPECT_TRUE(contains(error, "fighter 'red' is commanded with no commander: it stays passive")) << error;
  EXPECT_EQ(arena->mode(red), aip::ControlMode::kPassive);
  arena->set_commander(red, aip::Commander::load(env("AIP_COMMANDER_DIR") + "/red_commander.onnx", c, &error));
  EXPECT_FALSE(arena->set_mode(red, aip::ControlMode::kCommanded, &error));
  EXPECT_TRUE(contains(error, "with no puppet clips")) << error;
  arena->set_puppet(red, std::make_unique<aip::Puppet>(*clips, nq));
  EXPECT_FALSE(arena->set_mode(red, aip::ControlMode::kCommanded, &error));
  EXPECT_TRUE(contains(error, "with no tracker")) << error;
  // clips that lack a command of the commander's
  std::vector<aip::PuppetClip> guard_only;
  for (const aip::PuppetClip& clip : *clips)
    if (clip.command == "guard") guard_only.push_back(clip);
  arena->set_tracker(red, aip::Tracker::load(env("AIP_TRACKER_ONNX"), c, &error));
  arena->set_puppet(red, std::make_unique<aip::Puppet>(guard_only, nq));
  EXPECT_FALSE(arena->set_mode(red, aip::ControlMode::kCommanded, &error));
  EXPECT_TRUE(contains(error, "with puppet clips without the commander's command jab") ||
              contains(error, "puppet clips without the commander's command")) << error;
  arena->set_puppet(red, std::make_unique<aip::Puppet>(*clips, nq));
  ASSERT_TRUE(arena->set_mode(red, aip::ControlMode::kCommanded, &error)) << error;
  EXPECT_STREQ(aip::control_mode_name(arena->mode(red)), "commanded");
  EXPECT_EQ(arena->last_action(red), -1);
  arena->tick(4, &error);
  EXPECT_GE(arena->last_action(red), 0) << "a decision at policy step 0";
  EXPECT_TRUE(arena->take_fighter_error(red).empty());
  // removing the tracker leaves it passive, with the reason
  arena->set_tracker(red, nullptr);
  EXPECT_EQ(arena->mode(red), aip::ControlMode::kPassive);
  EXPECT_TRUE(contains(arena->take_fighter_error(red), "lost its tracker: the commanded fighter is passive now"));
}

}  // namespace
