#include "policy_model.h"

#include <chrono>
#include <cstring>

namespace aip {

using gdx::Variant;

void AIPPolicyModel::bind() {
  using P = AIPPolicyModel;
  const char* c = kClassName;
  gdx::bind_method<&P::load>(c, "load", {"path", "expected_inputs", "expected_outputs"});
  gdx::bind_method<&P::is_loaded>(c, "is_loaded");
  gdx::bind_method<&P::get_last_error>(c, "get_last_error");
  gdx::bind_method<&P::get_input_names>(c, "get_input_names");
  gdx::bind_method<&P::get_output_names>(c, "get_output_names");
  gdx::bind_method<&P::get_metadata>(c, "get_metadata");
  gdx::bind_method<&P::run>(c, "run", {"inputs"});
  gdx::bind_method<&P::get_last_run_usec>(c, "get_last_run_usec");
}

void AIPPolicyModel::fail(const std::string& p_message) {
  last_error_ = p_message;
  GDX_ERROR("AIPPolicyModel: " + p_message);
}

// Dictionary {name: [d0, d1, ...]} -> TensorSpecs; false with the reason on a malformed entry.
static bool specs_from_dictionary(const gdx::Dictionary& p_dict, std::vector<TensorSpec>* r_specs, std::string* r_error) {
  gdx::Array keys = p_dict.keys();
  for (int64_t i = 0; i < keys.size(); ++i) {
    TensorSpec spec;
    Variant key = keys.get(i);
    gdx::Array dims;
    if (!key.get(&spec.name) || !p_dict.get(key).get(&dims)) {
      *r_error = "expected signature entries as name: [dims], got " + key.stringify();
      return false;
    }
    for (int64_t d = 0; d < dims.size(); ++d) {
      int64_t n = 0;
      if (!dims.get(d).get(&n)) {
        *r_error = "dimension " + std::to_string(d) + " of '" + spec.name + "' is not an int";
        return false;
      }
      spec.shape.push_back(n);
    }
    r_specs->push_back(spec);
  }
  return true;
}

bool AIPPolicyModel::load(const std::string& p_path, const gdx::Dictionary& p_inputs, const gdx::Dictionary& p_outputs) {
  model_.reset();
  std::string error;
  std::unique_ptr<OnnxModel> model;
  std::string bytes;
  if (gdx::read_file(p_path, &bytes, &error))
    model = OnnxModel::load_bytes(p_path, bytes, &error);
  else
    error = "cannot load ONNX model '" + p_path + "': " + error;
  if (!model) {
    fail(error);
    return false;
  }
  std::vector<TensorSpec> inputs, outputs;
  if (!specs_from_dictionary(p_inputs, &inputs, &error) || !specs_from_dictionary(p_outputs, &outputs, &error)) {
    fail("'" + p_path + "': " + error);
    return false;
  }
  if (!inputs.empty() || !outputs.empty()) {
    error = model->check_signature(inputs, outputs);
    if (!error.empty()) {
      fail("model '" + p_path + "' refused: " + error);
      return false;
    }
  }
  model_ = std::move(model);
  last_error_.clear();
  return true;
}

gdx::Array AIPPolicyModel::get_input_names() const {
  gdx::Array out;
  if (model_)
    for (const TensorSpec& s : model_->inputs()) out.push_back(Variant(s.name));
  return out;
}

gdx::Array AIPPolicyModel::get_output_names() const {
  gdx::Array out;
  if (model_)
    for (const TensorSpec& s : model_->outputs()) out.push_back(Variant(s.name));
  return out;
}

gdx::Dictionary AIPPolicyModel::get_metadata() const {
  gdx::Dictionary out;
  if (model_)
    for (const auto& [key, value] : model_->metadata()) out.set(Variant(key), Variant(value));
  return out;
}

gdx::Dictionary AIPPolicyModel::run(const gdx::Dictionary& p_inputs) {
  gdx::Dictionary out;
  if (!model_) {
    GDX_WARN_ONCE("AIPPolicyModel.run: no model loaded");
    return out;
  }
  for (size_t i = 0; i < model_->inputs().size(); ++i) {
    const TensorSpec& spec = model_->inputs()[i];
    gdx::PackedFloat32Array values;
    if (!p_inputs.get(Variant(spec.name)).get(&values)) {
      fail("run: input '" + spec.name + "' missing or not a PackedFloat32Array");
      return out;
    }
    std::vector<float>& buffer = model_->input(int(i));
    if (values.size() != int64_t(buffer.size())) {
      fail("run: input '" + spec.name + "' has " + std::to_string(values.size()) + " values, expected " +
           std::to_string(buffer.size()) + " for shape " + shape_to_string(spec.shape));
      return out;
    }
    if (!buffer.empty()) std::memcpy(buffer.data(), values.data(), buffer.size() * sizeof(float));
  }
  const auto t0 = std::chrono::steady_clock::now();
  std::string error;
  const bool ok = model_->run(&error);
  run_usec_ = std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count();
  if (!ok) {
    fail(error);
    return out;
  }
  for (size_t i = 0; i < model_->outputs().size(); ++i)
    out.set(Variant(model_->outputs()[i].name), Variant(gdx::PackedFloat32Array(model_->output(int(i)))));
  return out;
}

}  // namespace aip
