// Parity of the rules the trainer implements too (docs/rules.md): the trainer's answers on recorded
// arena states (tests/python/rules_fixture.py: hits, falls, shapes, the balance assist, the
// physical puppet drive's root spring, the stand-keyframe reset) replayed through the core's
// Arena and rules.h. tests/python/test_rules_parity.py writes the fixtures and runs this with
// AIP_RULES_DIR and AIP_ARENA_XML set.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <set>
#include <sstream>
#include <tuple>

#include "core/arena.h"
#include "core/rules.h"

namespace {

std::string env(const char* p_name) {
  const char* v = std::getenv(p_name);
  return v ? v : "";
}

std::vector<double> numbers(std::istream& p_in, size_t p_count) {
  std::string line;
  std::getline(p_in, line);
  std::istringstream row(line);
  std::vector<double> out(p_count);
  for (double& v : out) row >> v;
  EXPECT_FALSE(row.fail()) << "expected " << p_count << " numbers, found: " << line.substr(0, 80);
  return out;
}

struct Fixture {
  std::unique_ptr<aip::Arena> arena;
  std::ifstream in;
  std::istringstream header;
};

// The arena and the fixture file, its header checked.
bool open(const char* p_file, const char* p_magic, Fixture* r_fx) {
  std::string error;
  r_fx->arena = aip::Arena::load_file(env("AIP_ARENA_XML"), &error);
  EXPECT_NE(r_fx->arena, nullptr) << error;
  r_fx->in.open(env("AIP_RULES_DIR") + "/" + p_file);
  std::string line;
  if (!r_fx->arena || !std::getline(r_fx->in, line)) {
    ADD_FAILURE() << env("AIP_RULES_DIR") << "/" << p_file << " missing";
    return false;
  }
  r_fx->header.str(line);
  std::string magic, version;
  r_fx->header >> magic >> version;
  EXPECT_EQ(magic, p_magic) << line;
  EXPECT_EQ(version, "1") << line;
  return magic == p_magic;
}

void set_state(aip::Arena& p_arena, const std::vector<double>& p_qpos, const std::vector<double>* p_qvel = nullptr) {
  const mjModel* m = p_arena.world().model();
  mjData* d = p_arena.world().data();
  std::copy(p_qpos.begin(), p_qpos.end(), d->qpos);
  if (p_qvel) std::copy(p_qvel->begin(), p_qvel->end(), d->qvel);
  mj_kinematics(m, d);
}

#define SKIP_WITHOUT_FIXTURES()                                                    \
  if (env("AIP_RULES_DIR").empty() || env("AIP_ARENA_XML").empty())               \
  GTEST_SKIP() << "AIP_RULES_DIR / AIP_ARENA_XML not set (run through pytest)"

TEST(RulesParity, HitsMatchTheTrainersStepByStep) {
  SKIP_WITHOUT_FIXTURES();
  Fixture fx;
  ASSERT_TRUE(open("hits.txt", "aip-rules-hits", &fx));
  int sequences = 0, nq = 0;
  double dt = 0;
  fx.header >> sequences >> nq >> dt;
  ASSERT_EQ(nq, fx.arena->world().model()->nq);
  int total = 0;
  for (int s = 0; s < sequences; ++s) {
    std::string line, word, name;
    int steps = 0;
    ASSERT_TRUE(std::getline(fx.in, line));
    std::istringstream head(line);
    head >> word >> name >> steps;
    ASSERT_EQ(word, "seq") << line;
    std::vector<std::vector<double>> states;
    for (int k = 0; k <= steps; ++k) states.push_back(numbers(fx.in, size_t(nq)));
    // A bout starts untouched, its first poses those of the first state.
    fx.arena->reset_bout();
    set_state(*fx.arena, states[0]);
    fx.arena->rebase_hits();
    for (int k = 1; k <= steps; ++k) {
      ASSERT_TRUE(std::getline(fx.in, line));
      std::istringstream want_row(line);
      int count = 0;
      want_row >> word >> count;
      ASSERT_EQ(word, "hits") << line;
      std::set<std::tuple<int, int, int>> want, got;
      for (int i = 0; i < count; ++i) {
        int a, g, b;
        want_row >> a >> g >> b;
        want.emplace(a, g, b);
      }
      set_state(*fx.arena, states[size_t(k)]);
      for (const aip::HitEvent& h : fx.arena->evaluate_hits(dt)) {
        got.emplace(h.attacker, h.glove_geom, h.target_body);
        EXPECT_GE(h.speed_mps, fx.arena->hit_speed_mps);
      }
      EXPECT_EQ(got, want) << name << ", step " << k;
      total += count;
    }
  }
  EXPECT_GT(total, 0) << "no sequence holds a hit: a fixture that cannot tell";
}

TEST(RulesParity, FallsMatchTheTrainersOnEveryState) {
  SKIP_WITHOUT_FIXTURES();
  Fixture fx;
  ASSERT_TRUE(open("falls.txt", "aip-rules-falls", &fx));
  int count = 0, nq = 0;
  fx.header >> count >> nq;
  ASSERT_EQ(nq, fx.arena->world().model()->nq);
  ASSERT_EQ(fx.arena->fall_margin_m, aip::rules::kFallMarginM);
  const mjModel* m = fx.arena->world().model();
  int falls = 0;
  for (int i = 0; i < count; ++i) {
    std::string line, word, name;
    int down[2];
    double lowest[2];
    ASSERT_TRUE(std::getline(fx.in, line));
    std::istringstream head(line);
    head >> word >> name >> down[0] >> down[1] >> lowest[0] >> lowest[1];
    ASSERT_EQ(word, "state") << line;
    set_state(*fx.arena, numbers(fx.in, size_t(nq)));
    for (int f = 0; f < 2; ++f) {
      double low = 1e9;
      for (int g : fx.arena->layout(f).fall_geom_ids)
        low = std::min(low, aip::geom_lowest_point(m, fx.arena->world().data(), g));
      EXPECT_NEAR(low, lowest[f], 1e-12) << name << ", fighter " << f;
      EXPECT_EQ(fx.arena->fallen(f), down[f] != 0) << name << ", fighter " << f << ": lowest point " << low;
      falls += down[f];
    }
  }
  EXPECT_GT(falls, 0);
}

TEST(RulesParity, LowestPointsOfEveryShapeMatchTheTrainers) {
  SKIP_WITHOUT_FIXTURES();
  std::string error;
  auto world = aip::World::load_file(env("AIP_RULES_DIR") + "/shapes.xml", &error);
  ASSERT_NE(world, nullptr) << error;
  std::ifstream in(env("AIP_RULES_DIR") + "/shapes.txt");
  std::string line, magic, version;
  ASSERT_TRUE(std::getline(in, line));
  std::istringstream head(line);
  int count = 0, nq = 0, ngeom = 0;
  head >> magic >> version >> count >> nq >> ngeom;
  ASSERT_EQ(magic, "aip-rules-shapes") << line;
  ASSERT_EQ(nq, world->model()->nq);
  ASSERT_EQ(ngeom, world->geom_count());
  for (int i = 0; i < count; ++i) {
    const std::vector<double> q = numbers(in, size_t(nq)), want = numbers(in, size_t(ngeom));
    std::copy(q.begin(), q.end(), world->data()->qpos);
    world->forward_kinematics();
    for (int g = 0; g < ngeom; ++g)
      EXPECT_NEAR(aip::geom_lowest_point(world->model(), world->data(), g), want[size_t(g)], 1e-12)
          << "state " << i << ", geom " << world->geom_name(g) << " (type " << world->model()->geom_type[g] << ")";
  }
}

TEST(RulesParity, BalanceAssistTorqueMatchesTheTrainers) {
  SKIP_WITHOUT_FIXTURES();
  Fixture fx;
  ASSERT_TRUE(open("assist.txt", "aip-rules-assist", &fx));
  int count = 0, nq = 0, nv = 0;
  fx.header >> count >> nq >> nv;
  ASSERT_EQ(nv, fx.arena->world().model()->nv);
  int helped = 0;
  for (int i = 0; i < count; ++i) {
    std::string line, word, name;
    int f = 0;
    double strength = 0, want[3];
    ASSERT_TRUE(std::getline(fx.in, line));
    std::istringstream head(line);
    head >> word >> name >> f >> strength >> want[0] >> want[1] >> want[2];
    ASSERT_EQ(word, "case") << line;
    const std::vector<double> q = numbers(fx.in, size_t(nq)), v = numbers(fx.in, size_t(nv));
    set_state(*fx.arena, q, &v);
    fx.arena->set_balance_assist(f, aip::BalanceAssist{strength});
    double got[3];
    fx.arena->balance_assist_torque(f, got);
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(got[k], want[k], 1e-9 * (1 + std::fabs(want[k]))) << name << ", fighter " << f << ", axis " << k;
    helped += std::fabs(want[0]) + std::fabs(want[1]) > 1.0;
  }
  EXPECT_GT(helped, 0);
}

TEST(RulesParity, PuppetRootWrenchMatchesTheTrainers) {
  SKIP_WITHOUT_FIXTURES();
  Fixture fx;
  ASSERT_TRUE(open("puppet.txt", "aip-rules-puppet", &fx));
  int count = 0, nq = 0, nv = 0;
  fx.header >> count >> nq >> nv;
  const size_t fq = fx.arena->layout(0).qpos_index.size(), fv = fx.arena->layout(0).qvel_index.size();
  for (int i = 0; i < count; ++i) {
    std::string line, word, name;
    int f = 0;
    double want[6];
    ASSERT_TRUE(std::getline(fx.in, line));
    std::istringstream head(line);
    head >> word >> name >> f;
    for (double& w : want) head >> w;
    ASSERT_EQ(word, "case") << line;
    const std::vector<double> q = numbers(fx.in, size_t(nq)), v = numbers(fx.in, size_t(nv));
    const std::vector<double> tq = numbers(fx.in, fq), tv = numbers(fx.in, fv);
    set_state(*fx.arena, q, &v);
    double force[3], torque[3];
    fx.arena->puppet_root_wrench(f, tq.data(), tv.data(), force, torque);
    for (int k = 0; k < 3; ++k) {
      EXPECT_NEAR(force[k], want[k], 1e-9 * (1 + std::fabs(want[k]))) << name << ", fighter " << f << ", force " << k;
      EXPECT_NEAR(torque[k], want[3 + k], 1e-9 * (1 + std::fabs(want[3 + k]))) << name << ", fighter " << f << ", torque " << k;
    }
  }
}

TEST(RulesParity, StandKeyframeResetMatchesTheTrainers) {
  SKIP_WITHOUT_FIXTURES();
  Fixture fx;
  ASSERT_TRUE(open("reset.txt", "aip-rules-reset", &fx));
  const mjModel* m = fx.arena->world().model();
  int nq = 0, nv = 0, nu = 0, nbody = 0;
  fx.header >> nq >> nv >> nu >> nbody;
  ASSERT_EQ(nq, m->nq);
  ASSERT_EQ(nu, m->nu);
  const std::vector<double> q = numbers(fx.in, size_t(nq)), v = numbers(fx.in, size_t(nv));
  const std::vector<double> ctrl = numbers(fx.in, size_t(nu)), xpos = numbers(fx.in, size_t(3 * nbody));
  // Dirty the state first: the reset must put back everything.
  mjData* d = fx.arena->world().data();
  for (int i = 0; i < m->nv; ++i) d->qvel[i] = 0.1 * i;
  for (int i = 0; i < m->nu; ++i) d->ctrl[i] = 0.5;
  fx.arena->reset_bout();
  EXPECT_EQ(fx.arena->step_count(), 0);
  for (int i = 0; i < nq; ++i) EXPECT_EQ(d->qpos[i], q[size_t(i)]) << "qpos " << i;
  for (int i = 0; i < nv; ++i) EXPECT_EQ(d->qvel[i], v[size_t(i)]) << "qvel " << i;
  for (int i = 0; i < nu; ++i) EXPECT_EQ(d->ctrl[i], ctrl[size_t(i)]) << "ctrl " << i;
  for (int i = 0; i < 3 * nbody; ++i) EXPECT_NEAR(d->xpos[i], xpos[size_t(i)], 1e-12) << "xpos " << i;
  for (int i = 0; i < 6 * m->nbody; ++i) EXPECT_EQ(d->xfrc_applied[i], 0.0) << "xfrc_applied " << i;
  // A passive fighter holds the keyframe's ctrl, as the trainer's reset sets it.
  std::string error;
  fx.arena->tick(1, &error);
  for (int f = 0; f < fx.arena->fighter_count(); ++f)
    for (int a : fx.arena->layout(f).actuator_ids) EXPECT_EQ(d->ctrl[a], ctrl[size_t(a)]) << "ctrl " << a;
}

}  // namespace
