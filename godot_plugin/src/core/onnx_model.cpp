#include "onnx_model.h"

#include <onnxruntime_c_api.h>

#include <fstream>
#include <iterator>
#include <mutex>

namespace aip {

namespace {

const OrtApi* ort_api() {
  static const OrtApi* api = OrtGetApiBase()->GetApi(ORT_API_VERSION);
  return api;
}

// Turns a status into a message (empty when OK) and releases it.
std::string take_status(OrtStatus* p_status) {
  if (!p_status) return "";
  std::string msg = ort_api()->GetErrorMessage(p_status);
  ort_api()->ReleaseStatus(p_status);
  return msg.empty() ? "unknown ONNX Runtime error" : msg;
}

// One ONNX Runtime environment for the process, created on first use.
OrtEnv* shared_env(std::string* r_error) {
  static std::once_flag once;
  static OrtEnv* env = nullptr;
  static std::string env_error;
  std::call_once(once, [] { env_error = take_status(ort_api()->CreateEnv(ORT_LOGGING_LEVEL_WARNING, "aip", &env)); });
  if (!env && r_error) *r_error = "cannot create the ONNX Runtime environment: " + env_error;
  return env;
}

}  // namespace

int64_t TensorSpec::element_count() const {
  int64_t n = 1;
  for (int64_t d : shape) n *= (d < 0 ? 1 : d);
  return n;
}

std::string shape_to_string(const std::vector<int64_t>& p_shape) {
  std::string s = "[";
  for (size_t i = 0; i < p_shape.size(); ++i) {
    if (i) s += ", ";
    s += p_shape[i] < 0 ? "?" : std::to_string(p_shape[i]);
  }
  return s + "]";
}

struct OnnxModel::Impl {
  OrtSession* session = nullptr;
  OrtMemoryInfo* memory = nullptr;
  std::vector<OrtValue*> input_values;
  std::vector<OrtValue*> output_values;
  std::vector<const char*> input_names;
  std::vector<const char*> output_names;

  ~Impl() {
    const OrtApi* api = ort_api();
    for (OrtValue* v : input_values) api->ReleaseValue(v);
    for (OrtValue* v : output_values) api->ReleaseValue(v);
    if (memory) api->ReleaseMemoryInfo(memory);
    if (session) api->ReleaseSession(session);
  }
};

OnnxModel::~OnnxModel() = default;

// Reads name and float32 shape of input or output p_index; returns an error message or "".
static std::string read_spec(OrtSession* p_session, OrtAllocator* p_alloc, bool p_input, size_t p_index, TensorSpec* r_spec) {
  const OrtApi* api = ort_api();
  char* name = nullptr;
  std::string err = take_status(p_input ? api->SessionGetInputName(p_session, p_index, p_alloc, &name)
                                        : api->SessionGetOutputName(p_session, p_index, p_alloc, &name));
  if (!err.empty()) return err;
  r_spec->name = name;
  p_alloc->Free(p_alloc, name);

  OrtTypeInfo* type_info = nullptr;
  err = take_status(p_input ? api->SessionGetInputTypeInfo(p_session, p_index, &type_info)
                            : api->SessionGetOutputTypeInfo(p_session, p_index, &type_info));
  if (!err.empty()) return err;
  const OrtTensorTypeAndShapeInfo* tensor = nullptr;
  err = take_status(api->CastTypeInfoToTensorInfo(type_info, &tensor));
  if (err.empty() && !tensor) err = "is not a tensor";
  ONNXTensorElementDataType type = ONNX_TENSOR_ELEMENT_DATA_TYPE_UNDEFINED;
  size_t rank = 0;
  if (err.empty()) err = take_status(api->GetTensorElementType(tensor, &type));
  if (err.empty() && type != ONNX_TENSOR_ELEMENT_DATA_TYPE_FLOAT) err = "is not a float32 tensor (element type " + std::to_string(int(type)) + ")";
  if (err.empty()) err = take_status(api->GetDimensionsCount(tensor, &rank));
  if (err.empty()) {
    r_spec->shape.resize(rank);
    err = take_status(api->GetDimensions(tensor, r_spec->shape.data(), rank));
  }
  api->ReleaseTypeInfo(type_info);
  if (!err.empty()) return (p_input ? "input '" : "output '") + r_spec->name + "' " + err;
  return "";
}

std::unique_ptr<OnnxModel> OnnxModel::load(const std::string& p_path, std::string* r_error) {
  std::ifstream in(p_path, std::ios::binary);
  if (!in) {
    if (r_error) *r_error = "cannot load ONNX model '" + p_path + "': file not found or not readable";
    return nullptr;
  }
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  return load_bytes(p_path, bytes, r_error);
}

std::unique_ptr<OnnxModel> OnnxModel::load_bytes(const std::string& p_name, const std::string& p_bytes, std::string* r_error) {
  auto fail = [&](const std::string& p_why) -> std::unique_ptr<OnnxModel> {
    if (r_error) *r_error = "cannot load ONNX model '" + p_name + "': " + p_why;
    return nullptr;
  };
  if (p_bytes.empty()) return fail("the file is empty");
  std::string err;
  OrtEnv* env = shared_env(&err);
  if (!env) return fail(err);
  const OrtApi* api = ort_api();

  std::unique_ptr<OnnxModel> model(new OnnxModel());
  model->path_ = p_name;
  model->impl_ = std::make_unique<Impl>();
  Impl& impl = *model->impl_;

  OrtSessionOptions* options = nullptr;
  err = take_status(api->CreateSessionOptions(&options));
  if (err.empty()) err = take_status(api->SetIntraOpNumThreads(options, 1));
  if (err.empty()) err = take_status(api->SetInterOpNumThreads(options, 1));
  if (err.empty()) err = take_status(api->SetSessionGraphOptimizationLevel(options, ORT_ENABLE_ALL));
  if (err.empty()) err = take_status(api->CreateSessionFromArray(env, p_bytes.data(), p_bytes.size(), options, &impl.session));
  if (options) api->ReleaseSessionOptions(options);
  if (!err.empty()) return fail(err);

  OrtAllocator* alloc = nullptr;
  err = take_status(api->GetAllocatorWithDefaultOptions(&alloc));
  if (!err.empty()) return fail(err);

  // Signature: every input and output must be a float32 tensor.
  size_t n_in = 0, n_out = 0;
  err = take_status(api->SessionGetInputCount(impl.session, &n_in));
  if (err.empty()) err = take_status(api->SessionGetOutputCount(impl.session, &n_out));
  if (!err.empty()) return fail(err);
  model->inputs_.resize(n_in);
  model->outputs_.resize(n_out);
  for (size_t i = 0; i < n_in; ++i)
    if (!(err = read_spec(impl.session, alloc, true, i, &model->inputs_[i])).empty()) return fail(err);
  for (size_t i = 0; i < n_out; ++i)
    if (!(err = read_spec(impl.session, alloc, false, i, &model->outputs_[i])).empty()) return fail(err);

  // Custom metadata (key -> value), as written by the exporter.
  OrtModelMetadata* meta = nullptr;
  err = take_status(api->SessionGetModelMetadata(impl.session, &meta));
  if (err.empty()) {
    char** keys = nullptr;
    int64_t n_keys = 0;
    err = take_status(api->ModelMetadataGetCustomMetadataMapKeys(meta, alloc, &keys, &n_keys));
    for (int64_t k = 0; err.empty() && k < n_keys; ++k) {
      char* value = nullptr;
      err = take_status(api->ModelMetadataLookupCustomMetadataMap(meta, alloc, keys[k], &value));
      if (err.empty() && value) {
        model->metadata_[keys[k]] = value;
        alloc->Free(alloc, value);
      }
    }
    for (int64_t k = 0; k < n_keys; ++k) alloc->Free(alloc, keys[k]);
    if (keys) alloc->Free(alloc, keys);
    api->ReleaseModelMetadata(meta);
  }
  if (!err.empty()) return fail("reading metadata: " + err);

  // Buffers bound once to ONNX Runtime values; run() reuses them.
  err = take_status(api->CreateCpuMemoryInfo(OrtArenaAllocator, OrtMemTypeDefault, &impl.memory));
  if (!err.empty()) return fail(err);
  auto bind = [&](const TensorSpec& p_spec, std::vector<float>* r_buffer, std::vector<OrtValue*>* r_values) {
    std::vector<int64_t> shape = p_spec.shape;
    for (int64_t& d : shape) d = d < 0 ? 1 : d;
    r_buffer->assign(size_t(p_spec.element_count()), 0.0f);
    OrtValue* value = nullptr;
    std::string e = take_status(api->CreateTensorWithDataAsOrtValue(
        impl.memory, r_buffer->data(), r_buffer->size() * sizeof(float), shape.data(), shape.size(),
        ONNX_TENSOR_ELEMENT_DATA_TYPE_FLOAT, &value));
    r_values->push_back(value);
    return e;
  };
  model->input_buffers_.resize(n_in);
  model->output_buffers_.resize(n_out);
  for (size_t i = 0; i < n_in; ++i) {
    if (!(err = bind(model->inputs_[i], &model->input_buffers_[i], &impl.input_values)).empty()) return fail(err);
    impl.input_names.push_back(model->inputs_[i].name.c_str());
  }
  for (size_t i = 0; i < n_out; ++i) {
    if (!(err = bind(model->outputs_[i], &model->output_buffers_[i], &impl.output_values)).empty()) return fail(err);
    impl.output_names.push_back(model->outputs_[i].name.c_str());
  }
  return model;
}

static std::string check_list(const char* p_what, const std::vector<TensorSpec>& p_have,
                              const std::vector<TensorSpec>& p_want) {
  for (const TensorSpec& want : p_want) {
    const TensorSpec* have = nullptr;
    for (const TensorSpec& h : p_have)
      if (h.name == want.name) have = &h;
    if (!have) {
      std::string names;
      for (const TensorSpec& h : p_have) names += (names.empty() ? "" : ", ") + h.name;
      return std::string("expected ") + p_what + " '" + want.name + "', the model has: " + (names.empty() ? "none" : names);
    }
    bool same = have->shape.size() == want.shape.size();
    for (size_t d = 0; same && d < want.shape.size(); ++d)
      same = want.shape[d] < 0 || have->shape[d] < 0 || want.shape[d] == have->shape[d];
    if (!same)
      return std::string(p_what) + " '" + want.name + "' has shape " + shape_to_string(have->shape) +
             ", expected " + shape_to_string(want.shape);
  }
  if (p_have.size() != p_want.size())
    return std::string("the model has ") + std::to_string(p_have.size()) + " " + p_what + "s, expected " +
           std::to_string(p_want.size());
  return "";
}

std::string OnnxModel::check_signature(const std::vector<TensorSpec>& p_inputs,
                                       const std::vector<TensorSpec>& p_outputs) const {
  std::string err = check_list("input", inputs_, p_inputs);
  if (err.empty()) err = check_list("output", outputs_, p_outputs);
  return err;
}

int OnnxModel::input_index(const std::string& p_name) const {
  for (size_t i = 0; i < inputs_.size(); ++i)
    if (inputs_[i].name == p_name) return int(i);
  return -1;
}

int OnnxModel::output_index(const std::string& p_name) const {
  for (size_t i = 0; i < outputs_.size(); ++i)
    if (outputs_[i].name == p_name) return int(i);
  return -1;
}

bool OnnxModel::run(std::string* r_error) {
  Impl& impl = *impl_;
  std::string err = take_status(ort_api()->Run(impl.session, nullptr, impl.input_names.data(),
                                               impl.input_values.data(), impl.input_values.size(),
                                               impl.output_names.data(), impl.output_names.size(),
                                               impl.output_values.data()));
  if (err.empty()) return true;
  if (r_error) *r_error = "ONNX model '" + path_ + "' failed to run: " + err;
  return false;
}

}  // namespace aip
