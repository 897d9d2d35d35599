// Parity of the runtime's clip player (aip::Puppet) with the trainer's (aip.clip_player): a script
// of commands, turns, hold_within and peeks, and the poses the Python player reached, written by
// tests/python/test_clip_player.py (write_clip_player_fixture); tests/python/test_core_cpp.py runs
// this with AIP_CLIP_PLAYER_DIR and AIP_PUPPET_CLIPS set.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <map>
#include <sstream>

#include "core/puppet.h"

namespace {

std::string env(const char* p_name) {
  const char* v = std::getenv(p_name);
  return v ? v : "";
}

TEST(ClipPlayerParity, PosesAndPeeksMatchThePythonPlayer) {
  if (env("AIP_CLIP_PLAYER_DIR").empty() || env("AIP_PUPPET_CLIPS").empty())
    GTEST_SKIP() << "AIP_CLIP_PLAYER_DIR / AIP_PUPPET_CLIPS not set (run through pytest)";
  std::string error;
  auto clips = aip::load_puppet_clips(env("AIP_PUPPET_CLIPS"), &error);
  ASSERT_NE(clips, nullptr) << error;
  const int nq = (*clips)[0].nq;
  aip::Puppet puppet(*clips, nq);

  std::ifstream script(env("AIP_CLIP_PLAYER_DIR") + "/clip_player_script.txt");
  std::string line, magic, version;
  ASSERT_TRUE(std::getline(script, line));
  std::istringstream head(line);
  double dt = 0;
  int steps = 0;
  head >> magic >> version >> dt >> steps;
  ASSERT_EQ(magic, "aip-clip-player-script") << line;
  ASSERT_GT(steps, 0);
  std::multimap<int, std::string> events;  // step -> the rest of its line
  std::vector<double> start(static_cast<size_t>(nq));
  while (std::getline(script, line)) {
    std::istringstream row(line);
    std::string word;
    row >> word;
    if (word == "reset") {
      for (double& v : start) row >> v;
      ASSERT_FALSE(row.fail()) << line;
    } else if (word == "at") {
      int step = 0;
      row >> step;
      std::string rest;
      std::getline(row, rest);
      events.emplace(step, rest);
    } else if (!word.empty()) {
      FAIL() << "unknown script line: " << line;
    }
  }
  puppet.reset(start.data());

  std::ifstream expected(env("AIP_CLIP_PLAYER_DIR") + "/clip_player_expected.txt");
  std::vector<std::vector<double>> poses;
  std::vector<std::vector<double>> peeks;
  auto read_row = [&](size_t p_count) {
    std::vector<double> out(p_count);
    for (double& v : out) expected >> v;
    return out;
  };
  std::vector<double> q(static_cast<size_t>(nq)), v(static_cast<size_t>(nq - 1));
  std::vector<std::vector<double>> our_peeks;
  std::vector<size_t> peek_sizes;
  double worst = 0;
  for (int s = 0; s < steps; ++s) {
    auto range = events.equal_range(s);
    for (auto it = range.first; it != range.second; ++it) {
      std::istringstream row(it->second);
      std::string kind;
      row >> kind;
      if (kind == "command") {
        std::string name;
        row >> name;
        ASSERT_TRUE(puppet.command(name, &error)) << error;
      } else if (kind == "turn_rate") {
        row >> puppet.turn_rate;
      } else if (kind == "hold_within") {
        double xy[2], max_m;
        row >> xy[0] >> xy[1] >> max_m;
        puppet.hold_within(xy, max_m);
      } else if (kind == "peek") {
        double step_s = 0;
        size_t k = 0;
        row >> step_s >> k;
        std::vector<double> ahead(k);
        for (double& t : ahead) row >> t;
        std::vector<double> frames(k * size_t(nq));
        puppet.peek_frames(ahead, step_s, frames.data());
        our_peeks.push_back(frames);
      } else {
        FAIL() << "unknown event '" << kind << "' at step " << s;
      }
    }
    puppet.advance(dt, q.data(), v.data());
    const std::vector<double> want = read_row(size_t(nq));
    ASSERT_FALSE(expected.fail()) << "expected poses end at step " << s;
    for (int k = 0; k < nq; ++k) worst = std::max(worst, std::fabs(q[size_t(k)] - want[size_t(k)]));
    ASSERT_LE(worst, 1e-9) << "pose differs from the Python player's at step " << s << " (command "
                           << puppet.current_command() << ")";
  }
  double worst_peek = 0;
  for (const std::vector<double>& ours : our_peeks) {
    const std::vector<double> want = read_row(ours.size());
    ASSERT_FALSE(expected.fail()) << "expected peeks end early";
    for (size_t i = 0; i < ours.size(); ++i) worst_peek = std::max(worst_peek, std::fabs(ours[i] - want[i]));
  }
  EXPECT_GT(our_peeks.size(), 0u);
  EXPECT_LE(worst_peek, 1e-9);
  std::printf("[ parity ] clip player, %d steps, %zu peeks: max |dq| %.2e, peeks %.2e\n", steps, our_peeks.size(), worst,
              worst_peek);
}

}  // namespace
