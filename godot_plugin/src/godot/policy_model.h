// AIPPolicyModel (RefCounted): an ONNX model loaded through the core's OnnxModel, its signature
// checked, run from GDScript with named float inputs.
#pragma once

#include <memory>
#include <string>

#include "core/onnx_model.h"
#include "gdx/classdb.h"

namespace aip {

class AIPPolicyModel : public gdx::Wrapped {
 public:
  static constexpr const char* kClassName = "AIPPolicyModel";
  static constexpr const char* kParentName = "RefCounted";
  static void bind();

  // Loads p_path. p_inputs / p_outputs map tensor names to expected shapes (Arrays of ints,
  // -1 for any); empty Dictionaries skip the check. On failure the model stays unloaded and the
  // reason is reported through Godot's error output and kept in get_last_error().
  bool load(const std::string& p_path, const gdx::Dictionary& p_inputs, const gdx::Dictionary& p_outputs);
  bool is_loaded() const { return model_ != nullptr; }
  std::string get_last_error() const { return last_error_; }
  gdx::Array get_input_names() const;
  gdx::Array get_output_names() const;
  gdx::Dictionary get_metadata() const;
  // Inputs: name -> PackedFloat32Array (row-major, batch 1). Returns name -> PackedFloat32Array,
  // or an empty Dictionary (with the reason reported) when an input is missing or mis-sized.
  gdx::Dictionary run(const gdx::Dictionary& p_inputs);
  double get_last_run_usec() const { return run_usec_; }

 private:
  void fail(const std::string& p_message);
  std::unique_ptr<OnnxModel> model_;
  std::string last_error_;
  double run_usec_ = 0.0;
};

}  // namespace aip
