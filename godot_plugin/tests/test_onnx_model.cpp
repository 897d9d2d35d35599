// Core tests for aip::OnnxModel. The models and the values onnxruntime gave in Python are
// written by tests/python/test_core_cpp.py into $AIP_TEST_FIXTURES (ONNX files cannot be inlined).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <iterator>
#include <sstream>

#include "core/onnx_model.h"

namespace {

std::string fixtures() {
  const char* dir = std::getenv("AIP_TEST_FIXTURES");
  return dir ? dir : "";
}

#define REQUIRE_FIXTURES()                                                                      \
  if (fixtures().empty()) GTEST_SKIP() << "AIP_TEST_FIXTURES not set (run through pytest)";

// Reads whitespace-separated floats.
std::vector<float> read_floats(const std::string& p_path) {
  std::ifstream in(p_path);
  std::vector<float> out;
  float v;
  while (in >> v) out.push_back(v);
  return out;
}

TEST(OnnxModel, LoadsSignatureAndMetadata) {
  REQUIRE_FIXTURES();
  std::string error;
  auto model = aip::OnnxModel::load(fixtures() + "/tiny.onnx", &error);
  ASSERT_NE(model, nullptr) << error;
  ASSERT_EQ(model->inputs().size(), 1u);
  EXPECT_EQ(model->inputs()[0].name, "obs");
  EXPECT_EQ(model->inputs()[0].shape, (std::vector<int64_t>{1, 4}));
  EXPECT_EQ(model->outputs()[0].name, "act");
  EXPECT_EQ(model->metadata().at("purpose"), "test");
  EXPECT_EQ(model->check_signature({{"obs", {1, 4}}}, {{"act", {1, 3}}}), "");
  EXPECT_EQ(model->check_signature({{"obs", {-1, 4}}}, {{"act", {1, -1}}}), "");
}

TEST(OnnxModel, RunMatchesPythonOnnxruntime) {
  REQUIRE_FIXTURES();
  std::string error;
  auto model = aip::OnnxModel::load(fixtures() + "/tiny.onnx", &error);
  ASSERT_NE(model, nullptr) << error;
  const std::vector<float> obs = read_floats(fixtures() + "/tiny_obs.txt");
  const std::vector<float> act = read_floats(fixtures() + "/tiny_act.txt");
  ASSERT_EQ(obs.size() % 4, 0u);
  ASSERT_EQ(act.size() / 3, obs.size() / 4);
  double worst = 0;
  for (size_t c = 0; c < obs.size() / 4; ++c) {
    std::copy(obs.begin() + 4 * c, obs.begin() + 4 * c + 4, model->input(0).begin());
    ASSERT_TRUE(model->run(&error)) << error;
    for (int i = 0; i < 3; ++i) worst = std::max(worst, double(std::fabs(model->output(0)[i] - act[3 * c + i])));
  }
  EXPECT_LE(worst, 1e-6);
}

TEST(OnnxModel, WrongSignatureIsExplained) {
  REQUIRE_FIXTURES();
  std::string error;
  auto model = aip::OnnxModel::load(fixtures() + "/tiny.onnx", &error);
  ASSERT_NE(model, nullptr) << error;
  std::string why = model->check_signature({{"obs", {1, 8}}}, {{"act", {1, 3}}});
  EXPECT_NE(why.find("shape [1, 4], expected [1, 8]"), std::string::npos) << why;
  why = model->check_signature({{"qpos", {1, 4}}}, {{"act", {1, 3}}});
  EXPECT_NE(why.find("expected input 'qpos', the model has: obs"), std::string::npos) << why;
  why = model->check_signature({{"obs", {1, 4}}}, {{"ctrl", {1, 3}}});
  EXPECT_NE(why.find("output 'ctrl'"), std::string::npos) << why;
}

TEST(OnnxModel, MissingAndCorruptFilesAreRefused) {
  std::string error;
  EXPECT_EQ(aip::OnnxModel::load("/nonexistent/policy.onnx", &error), nullptr);
  EXPECT_NE(error.find("/nonexistent/policy.onnx"), std::string::npos) << error;
  const std::string garbage = testing::TempDir() + "/garbage.onnx";
  std::ofstream(garbage) << "definitely not protobuf";
  error.clear();
  EXPECT_EQ(aip::OnnxModel::load(garbage, &error), nullptr);
  EXPECT_NE(error.find("garbage.onnx"), std::string::npos) << error;
}

TEST(OnnxModel, LoadsFromBytesAsFromTheFile) {
  REQUIRE_FIXTURES();
  std::ifstream in(fixtures() + "/tiny.onnx", std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::string error;
  auto model = aip::OnnxModel::load_bytes("res://tiny.onnx", bytes, &error);
  ASSERT_NE(model, nullptr) << error;
  auto from_file = aip::OnnxModel::load(fixtures() + "/tiny.onnx", &error);
  ASSERT_NE(from_file, nullptr) << error;
  EXPECT_EQ(model->path(), "res://tiny.onnx");
  EXPECT_EQ(model->metadata(), from_file->metadata());
  EXPECT_EQ(model->inputs().size(), from_file->inputs().size());
  EXPECT_EQ(aip::OnnxModel::load_bytes("res://empty.onnx", "", &error), nullptr);
  EXPECT_NE(error.find("'res://empty.onnx': the file is empty"), std::string::npos) << error;
  EXPECT_EQ(aip::OnnxModel::load_bytes("res://junk.onnx", "definitely not protobuf", &error), nullptr);
  EXPECT_NE(error.find("cannot load ONNX model 'res://junk.onnx': "), std::string::npos) << error;
}

}  // namespace
