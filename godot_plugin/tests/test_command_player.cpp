// Core tests for the command players (core/command_player.h) on inline clips, and CommandPlayerParity:
// the Python players' traces (tests/python/test_command_player_parity.py, run with
// AIP_COMMAND_PLAYER_DIR and AIP_PUPPET_CLIPS set) replayed tick for tick.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <memory>
#include <sstream>

#include "core/command_player.h"
#include "core/puppet.h"

namespace {

constexpr double kDt = 1.0 / 120.0;
constexpr double kTickS = 2 * kDt;

// A clip of one hinge: frames at 30 fps, the hinge at p_angle, the root still at the origin.
aip::PuppetClip clip(const std::string& p_command, int p_frames, bool p_loop, double p_angle) {
  aip::PuppetClip c;
  c.name = p_command;
  c.command = p_command;
  c.fps = 30;
  c.loop = p_loop;
  c.nq = 8;
  for (int f = 0; f < p_frames; ++f) c.frames.insert(c.frames.end(), {0, 0, 1, 1, 0, 0, 0, p_angle});
  return c;
}

// Short one-shot moves (a punch is over before the next entry), a looping guard.
aip::Puppet puppet() {
  std::vector<aip::PuppetClip> clips = {clip("guard", 10, true, 0)};
  for (const char* c : {"jab", "cross", "hook", "dodge"}) clips.push_back(clip(c, 4, false, 0.5));
  for (const char* c : {"step_forward", "step_back", "step_left", "step_right"}) clips.push_back(clip(c, 6, false, 0.2));
  aip::Puppet p(std::move(clips), 8);
  const double q[8] = {0, 0, 1, 1, 0, 0, 0, 0};
  p.reset(q);
  return p;
}

// Plays p_ticks game ticks; (tick, command) at each tick where playing changed the current command
// (a move that ended hands back to the guard while the clips advance, between ticks).
template <typename F>
std::vector<std::pair<int, std::string>> run(aip::Puppet& p_puppet, int p_ticks, F p_play) {
  std::vector<std::pair<int, std::string>> out;
  double q[8], v[7];
  for (int i = 0; i < p_ticks; ++i) {
    const std::string before = p_puppet.current_command();
    p_play(i * kTickS);
    if (p_puppet.current_command() != before) out.emplace_back(i, p_puppet.current_command());
    for (int k = 0; k < 2; ++k) p_puppet.advance(kDt, q, v);
  }
  return out;
}

TEST(CommandPlayer, TheFirstEntryStartsAfterHalfASecondAndPunchesAreTapped) {
  aip::Puppet p = puppet();
  aip::ScriptPlayer player({{"jab", 0, 0.5}, {"cross", 0, 0.5}});
  const auto changes = run(p, 89, [&](double t) { player.play(p, t, kTickS); });
  // One tap each (the 4-frame punch is over long before the next entry), 0.5 s apart from 0.5 s.
  ASSERT_EQ(changes.size(), 2u);
  EXPECT_EQ(changes[0], std::make_pair(30, std::string("jab")));
  EXPECT_EQ(changes[1], std::make_pair(60, std::string("cross")));
}

TEST(CommandPlayer, AStepIsCommandedAgainWhileHeld) {
  aip::Puppet p = puppet();
  // step_forward held 0.7 s: its 6-frame clip (0.17 s) ends and is commanded again, then released.
  aip::ScriptPlayer player({{"step_forward", 0.7, 2.0}});
  const auto changes = run(p, 110, [&](double t) { player.play(p, t, kTickS); });
  int steps = 0;
  for (const auto& [tick, command] : changes) {
    if (command != "step_forward") continue;
    ++steps;
    EXPECT_GE(tick, 30);
    EXPECT_LE(tick * kTickS, 0.5 + 0.7 + 1e-9);
  }
  EXPECT_GE(steps, 3);
}

TEST(CommandPlayer, PressingWalksInThrowsTheCombinationAndStepsBack) {
  aip::Puppet p = puppet();
  aip::PressingPlayer player;  // reach 1.1 m
  // Far for 1 s, then within reach.
  const auto changes = run(p, 240, [&](double t) { player.play(p, t, kTickS, t < 1.0 ? 3.0 : 0.8); });
  std::vector<std::pair<int, std::string>> strikes, backs;
  int first_forward = -1;
  for (const auto& c : changes) {
    if (c.second == "step_forward" && first_forward < 0) first_forward = c.first;
    if (aip::is_strike(c.second)) strikes.push_back(c);
    if (c.second == "step_back") backs.push_back(c);
  }
  EXPECT_EQ(first_forward, 30);  // nothing before 0.5 s
  // Within reach from tick 60 (1 s): the combination starts there, its first punch at the next tick.
  ASSERT_GE(strikes.size(), 4u);
  const int start = 60;
  EXPECT_EQ(strikes[0], std::make_pair(start + 1, std::string("jab")));
  EXPECT_EQ(strikes[1].second, "jab");
  EXPECT_EQ(strikes[2].second, "cross");
  EXPECT_EQ(strikes[3].second, "hook");
  EXPECT_NEAR((strikes[1].first - start) * kTickS, 0.35, kTickS + 1e-9);
  EXPECT_NEAR((strikes[2].first - start) * kTickS, 0.75, kTickS + 1e-9);
  EXPECT_NEAR((strikes[3].first - start) * kTickS, 1.25, kTickS + 1e-9);
  // Then step_back, from the combination's end (1.95 s after it started), for 0.6 s.
  ASSERT_FALSE(backs.empty());
  EXPECT_NEAR((backs[0].first - start) * kTickS, 1.95, kTickS + 1e-9);
  for (const auto& b : backs) EXPECT_LT((b.first - start) * kTickS, 1.95 + 0.6);
}

TEST(CommandPlayer, FaceTurnsTowardTheTargetAtABoundedRate) {
  aip::Puppet p = puppet();
  const double root[7] = {0, 0, 1, 1, 0, 0, 0};  // facing +x
  const double left[2] = {1, 0.1}, behind[2] = {-1, -0.01}, ahead[2] = {5, 0};
  EXPECT_NEAR(aip::face_turn_rate(root, left), 3.0 * std::atan2(0.1, 1.0), 1e-12);
  EXPECT_DOUBLE_EQ(aip::face_turn_rate(root, behind), -2.5);
  EXPECT_DOUBLE_EQ(aip::face_turn_rate(root, ahead), 0.0);
  // face() takes the error from the puppet's own pose (its clips), wherever a body is.
  const double target[2] = {p.pose()[0] + 1.0, p.pose()[1] + 0.3};
  aip::face(p, target);
  EXPECT_DOUBLE_EQ(p.turn_rate, aip::face_turn_rate(p.pose(), target));
}

TEST(CommandPlayer, ScriptFilesAreCheckedWithFileAndLine) {
  const std::string path = testing::TempDir() + "/aip_script.txt";
  std::string error;
  const std::vector<std::string> commands = {"jab", "step_forward"};
  {
    std::ofstream(path) << "# warm-up\njab 0 0.5   # tapped\nstep_forward 0.4 0.6\n";
  }
  const aip::Script ok = aip::load_script(path, commands, &error);
  ASSERT_EQ(ok.size(), 2u) << error;
  EXPECT_EQ(ok[1].command, "step_forward");
  EXPECT_DOUBLE_EQ(ok[1].hold_s, 0.4);
  {
    std::ofstream(path) << "jab 0 0.5\nuppercut 0 1\n";
  }
  EXPECT_TRUE(aip::load_script(path, commands, &error).empty());
  EXPECT_NE(error.find("aip_script.txt:2: unknown command 'uppercut'; the clips know: jab, step_forward"), std::string::npos) << error;
  {
    std::ofstream(path) << "jab -1 0.5\n";
  }
  EXPECT_TRUE(aip::load_script(path, commands, &error).empty());
  EXPECT_NE(error.find(":1: expected '<command> <hold_s >= 0> <next_s > 0>'"), std::string::npos) << error;
  EXPECT_TRUE(aip::load_script(path + ".absent", commands, &error).empty());
  EXPECT_NE(error.find("cannot open"), std::string::npos) << error;
}

TEST(CommandPlayer, RandomScriptsAreSeededAndTapPunches) {
  const std::vector<std::string> commands = {"jab", "step_back"};
  const aip::Script a = aip::random_script(commands, 7, 50), b = aip::random_script(commands, 7, 50);
  ASSERT_EQ(a.size(), 50u);
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].command, b[i].command);
    EXPECT_EQ(a[i].hold_s, b[i].hold_s);
    if (aip::is_strike(a[i].command)) {
      EXPECT_EQ(a[i].hold_s, 0.0);
    }
    EXPECT_GT(a[i].next_s, a[i].hold_s);
  }
  EXPECT_TRUE(aip::random_script({}, 7, 5).empty());
}

// --- parity with aip.command_player ------------------------------------------------------------

TEST(CommandPlayerParity, TicksMatchThePythonPlayers) {
  const char* dir = std::getenv("AIP_COMMAND_PLAYER_DIR");
  const char* clips_path = std::getenv("AIP_PUPPET_CLIPS");
  if (!dir || !clips_path) GTEST_SKIP() << "AIP_COMMAND_PLAYER_DIR / AIP_PUPPET_CLIPS not set (run through pytest)";
  std::string error;
  auto clips = aip::load_puppet_clips(clips_path, &error);
  ASSERT_NE(clips, nullptr) << error;
  int traces = 0;
  for (const char* kind : {"script", "pressing"}) {
    std::ifstream in(std::string(dir) + "/command_player_" + kind + ".txt");
    if (!in) continue;
    ++traces;
    std::string line, magic, name;
    ASSERT_TRUE(std::getline(in, line));
    std::istringstream h(line);
    int version = 0, ticks = 0, tick_substeps = 0;
    size_t start = 0;
    double dt = 0, target[2] = {0, 0};
    h >> magic >> version >> name >> start >> ticks >> tick_substeps >> dt >> target[0] >> target[1];
    ASSERT_EQ(magic, "aip-command-player-trace") << line;
    ASSERT_EQ(name, kind);
    const int nq = (*clips)[0].nq;
    aip::Puppet puppet(*clips, nq);
    std::vector<double> q(static_cast<size_t>(nq)), v(static_cast<size_t>(nq - 1));
    ASSERT_TRUE(std::getline(in, line));
    std::istringstream reset(line);
    std::string word;
    reset >> word;
    for (double& x : q) reset >> x;
    ASSERT_EQ(word, "reset");
    puppet.reset(q.data());
    std::unique_ptr<aip::CommandPlayer> player;
    if (name == "script") {
      player = std::make_unique<aip::ScriptPlayer>(aip::kDemoScript, start);
    } else {
      player = std::make_unique<aip::PressingPlayer>(1.1, start);
    }
    double worst_pose = 0, worst_turn = 0;
    int command_mismatches = 0, first_mismatch = -1;
    for (int i = 0; i < ticks; ++i) {
      ASSERT_TRUE(std::getline(in, line)) << kind << ": the trace ends at tick " << i;
      std::istringstream row(line);
      double t = 0, distance = 0, turn = 0;
      std::string command;
      row >> t >> distance >> command >> turn;
      player->play(puppet, t, tick_substeps * dt, distance);
      aip::face(puppet, target);
      if (puppet.current_command() != command) {
        ++command_mismatches;
        if (first_mismatch < 0) first_mismatch = i;
      }
      worst_turn = std::max(worst_turn, std::fabs(puppet.turn_rate - turn));
      for (int k = 0; k < tick_substeps; ++k) puppet.advance(dt, q.data(), v.data());
      for (int k = 0; k < nq; ++k) {
        double want = 0;
        row >> want;
        worst_pose = std::max(worst_pose, std::fabs(q[size_t(k)] - want));
      }
      ASSERT_FALSE(row.fail()) << kind << ": short trace line " << i;
    }
    EXPECT_EQ(command_mismatches, 0) << kind << ": the first at tick " << first_mismatch;
    EXPECT_LE(worst_turn, 1e-9) << kind;
    EXPECT_LE(worst_pose, 1e-9) << kind;
    std::printf("[ parity ] command player '%s', %d ticks: commands equal at every tick, max |d turn rate| %.2e, max |d pose| %.2e\n",
                kind, ticks, worst_turn, worst_pose);
  }
  EXPECT_GT(traces, 0) << "no command_player_<kind>.txt in " << dir;
}

}  // namespace
