// Parity of the runtime with the trainer's exporter: ctrl on dataset states and a closed-loop
// bout. The exported models and fixtures come from export/export_onnx.py; tests/python/test_export.py
// writes them and runs this binary with AIP_POLICY_DIR and AIP_ARENA_XML set.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>

#include "core/arena.h"
#include "core/policy.h"

namespace {

std::string env(const char* p_name) {
  const char* v = std::getenv(p_name);
  return v ? v : "";
}

#define REQUIRE_EXPORT()                                                                      \
  if (env("AIP_POLICY_DIR").empty() || env("AIP_ARENA_XML").empty())                          \
    GTEST_SKIP() << "AIP_POLICY_DIR / AIP_ARENA_XML not set (run through pytest)";

std::unique_ptr<aip::Arena> load_arena() {
  std::string error;
  auto arena = aip::Arena::load_file(env("AIP_ARENA_XML"), &error);
  EXPECT_NE(arena, nullptr) << error;
  return arena;
}

std::unique_ptr<aip::Policy> load_policy(const aip::Arena& p_arena, const std::string& p_fighter) {
  std::string error;
  auto policy = aip::Policy::load(env("AIP_POLICY_DIR") + "/" + p_fighter + ".onnx", p_arena.contract(), &error);
  EXPECT_NE(policy, nullptr) << error;
  return policy;
}

TEST(PolicyParity, CtrlMatchesTheExporterOnDatasetStates) {
  REQUIRE_EXPORT();
  auto arena = load_arena();
  ASSERT_NE(arena, nullptr);
  const aip::PolicyContract c = arena->contract();
  std::unique_ptr<aip::Policy> policies[2] = {load_policy(*arena, "red"), load_policy(*arena, "blue")};
  ASSERT_TRUE(policies[0] && policies[1]);
  std::ifstream in(env("AIP_POLICY_DIR") + "/parity/states.txt");
  std::string line;
  ASSERT_TRUE(std::getline(in, line));
  ASSERT_EQ(line.rfind("aip-parity-states 1", 0), 0u) << line;
  double worst = 0;
  int cases = 0;
  while (std::getline(in, line)) {
    std::istringstream row(line);
    std::string fighter;
    row >> fighter;
    aip::RawState self, opp;
    auto read = [&](std::vector<float>* r, size_t n) {
      r->resize(n);
      for (float& v : *r) row >> v;
    };
    read(&self.qpos, size_t(c.nq));
    read(&self.qvel, size_t(c.nv));
    read(&self.xpos, size_t(3 * c.nbody));
    read(&opp.qpos, size_t(c.nq));
    read(&opp.qvel, size_t(c.nv));
    read(&opp.xpos, size_t(3 * c.nbody));
    std::vector<float> expected;
    read(&expected, size_t(c.nu));
    ASSERT_FALSE(row.fail()) << "short fixture line";
    std::vector<double> ctrl;
    std::string error;
    ASSERT_TRUE(policies[fighter == "red" ? 0 : 1]->act(self, opp, &ctrl, &error)) << error;
    for (int i = 0; i < c.nu; ++i) worst = std::max(worst, std::fabs(ctrl[size_t(i)] - double(expected[size_t(i)])));
    ++cases;
  }
  EXPECT_GT(cases, 0);
  EXPECT_LE(worst, 1e-5) << "largest ctrl difference over " << cases << " cases";
  std::printf("[ parity ] ctrl over %d cases: max |dctrl| = %.3e\n", cases, worst);
}

TEST(PolicyParity, ClosedLoopBoutMatchesTheExporter) {
  REQUIRE_EXPORT();
  auto arena = load_arena();
  ASSERT_NE(arena, nullptr);
  std::string error;
  for (int f = 0; f < 2; ++f) {
    arena->set_policy(f, load_policy(*arena, arena->layout(f).name));
    ASSERT_TRUE(arena->set_mode(f, aip::ControlMode::kPolicy, &error)) << error;
  }
  arena->reset_bout();
  std::ifstream in(env("AIP_POLICY_DIR") + "/parity/rollout.txt");
  std::string header;
  ASSERT_TRUE(std::getline(in, header));
  std::istringstream h(header);
  std::string magic, version;
  int steps = 0, substeps = 0, nbody = 0;
  h >> magic >> version >> steps >> substeps >> nbody;
  ASSERT_EQ(magic, "aip-parity-rollout");
  ASSERT_EQ(nbody, arena->world().body_count());
  ASSERT_EQ(substeps, arena->policy_decimation());
  double worst = 0;
  for (int s = 0; s < steps; ++s) {
    const aip::TickStats stats = arena->tick(substeps, &error);
    ASSERT_FALSE(stats.diverged) << error;
    ASSERT_EQ(arena->mode(0), aip::ControlMode::kPolicy) << "a policy failed during the bout";
    std::string line;
    ASSERT_TRUE(std::getline(in, line));
    std::istringstream row(line);
    const double* xpos = arena->world().data()->xpos;
    for (int i = 0; i < 3 * nbody; ++i) {
      double v;
      row >> v;
      worst = std::max(worst, std::fabs(v - xpos[i]));
    }
  }
  EXPECT_LE(worst, 1e-3) << "largest body position difference over the bout (m)";
  std::printf("[ parity ] %d policy steps closed loop: max |dx| = %.3e m\n", steps, worst);
}

TEST(PolicyParity, MismatchedModelsAreRefusedWithTheReason) {
  REQUIRE_EXPORT();
  auto arena = load_arena();
  ASSERT_NE(arena, nullptr);
  const struct { const char* file; const char* reason; } cases[] = {
      {"bad/other_arena.onnx", "another arena model"},
      {"bad/renamed_input.onnx", "expected input 'self_qpos'"},
      {"bad/wrong_shape.onnx", "shape"},
      {"bad/corrupt.onnx", "cannot load ONNX model"},
      {"bad/missing.onnx", "file not found"},
      {"bad/no_metadata.onnx", "aip/format_version"},
  };
  for (const auto& c : cases) {
    std::string error;
    auto policy = aip::Policy::load(env("AIP_POLICY_DIR") + "/" + c.file, arena->contract(), &error);
    EXPECT_EQ(policy, nullptr) << c.file;
    EXPECT_NE(error.find(c.reason), std::string::npos) << c.file << ": " << error;
  }
}

TEST(PolicyParity, PolicyFailingAtRunTimeLeavesTheFighterPassiveWithTheReason) {
  REQUIRE_EXPORT();
  auto arena = load_arena();
  ASSERT_NE(arena, nullptr);
  std::string error;
  auto policy = aip::Policy::load(env("AIP_POLICY_DIR") + "/bad/nan_ctrl.onnx", arena->contract(), &error);
  ASSERT_NE(policy, nullptr) << error;  // its signature and metadata are right
  arena->set_policy(0, std::move(policy));
  ASSERT_TRUE(arena->set_mode(0, aip::ControlMode::kPolicy, &error)) << error;
  const aip::TickStats stats = arena->tick(8, &error);
  EXPECT_FALSE(stats.diverged);
  EXPECT_EQ(arena->mode(0), aip::ControlMode::kPassive);
  const std::string why = arena->take_fighter_error(0);
  EXPECT_NE(why.find("non-finite ctrl"), std::string::npos) << why;
  EXPECT_EQ(arena->take_fighter_error(0), "");
  for (int i = 0; i < arena->world().model()->nu; ++i) EXPECT_TRUE(std::isfinite(arena->world().data()->ctrl[i]));
}

}  // namespace
