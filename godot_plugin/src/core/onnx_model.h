// An ONNX model run by ONNX Runtime on the calling thread, with its signature checked.
// Plain C++: no Godot headers. Every ONNX Runtime status is checked and turned into a message;
// nothing here throws or aborts.
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

namespace aip {

struct TensorSpec {
  std::string name;
  std::vector<int64_t> shape;  // -1 for a dynamic dimension
  int64_t element_count() const;  // dynamic dimensions count as 1 (the runtime runs batch 1)
};

std::string shape_to_string(const std::vector<int64_t>& p_shape);

class OnnxModel {
 public:
  // Returns null and fills r_error when the file is missing or not a model ONNX Runtime can run,
  // or when an input or output is not a float32 tensor.
  static std::unique_ptr<OnnxModel> load(const std::string& p_path, std::string* r_error);
  // The same from the file's bytes, read by the caller (Godot's file API); p_name stands for the
  // file in messages and path().
  static std::unique_ptr<OnnxModel> load_bytes(const std::string& p_name, const std::string& p_bytes, std::string* r_error);
  ~OnnxModel();
  OnnxModel(const OnnxModel&) = delete;
  OnnxModel& operator=(const OnnxModel&) = delete;

  const std::string& path() const { return path_; }
  const std::vector<TensorSpec>& inputs() const { return inputs_; }
  const std::vector<TensorSpec>& outputs() const { return outputs_; }
  const std::map<std::string, std::string>& metadata() const { return metadata_; }

  // Compares the model's inputs and outputs with the expected ones (same names, same order is not
  // required, same shapes with dynamic dimensions matching anything). Empty string when they
  // match, otherwise the first mismatch in words.
  std::string check_signature(const std::vector<TensorSpec>& p_inputs,
                              const std::vector<TensorSpec>& p_outputs) const;

  int input_index(const std::string& p_name) const;
  int output_index(const std::string& p_name) const;
  // Buffers bound to the model: fill inputs, call run(), read outputs.
  std::vector<float>& input(int p_index) { return input_buffers_[p_index]; }
  const std::vector<float>& output(int p_index) const { return output_buffers_[p_index]; }
  bool run(std::string* r_error);

 private:
  OnnxModel() = default;
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::string path_;
  std::vector<TensorSpec> inputs_;
  std::vector<TensorSpec> outputs_;
  std::map<std::string, std::string> metadata_;
  std::vector<std::vector<float>> input_buffers_;
  std::vector<std::vector<float>> output_buffers_;
};

}  // namespace aip
