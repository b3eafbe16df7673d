#include "neural/onnx_model.h"

#include <onnxruntime_c_api.h>

#include <algorithm>
#include <cstring>
#include <stdexcept>

#include "core/error.h"

namespace knit {
namespace {
// The C API table of the header this was built with; the library serves older API versions.
const OrtApi& api() {
  static const OrtApi* table = OrtGetApiBase()->GetApi(ORT_API_VERSION);
  if (!table) throw std::runtime_error("ONNX Runtime " + std::string(OrtGetApiBase()->GetVersionString()) +
                                       " does not provide C API version " + std::to_string(ORT_API_VERSION));
  return *table;
}

// One environment for the process (ONNX Runtime allows one).
OrtEnv* environment() {
  static OrtEnv* env = [] {
    OrtEnv* e = nullptr;
    if (OrtStatus* s = api().CreateEnv(ORT_LOGGING_LEVEL_ERROR, "knitwear", &e)) {
      const std::string msg = api().GetErrorMessage(s);
      api().ReleaseStatus(s);
      throw std::runtime_error("ONNX Runtime: " + msg);
    }
    return e;
  }();
  return env;
}

// Throws with the status's message (prefixed by `what`) and releases it.
void check(OrtStatus* s, const std::string& what) {
  if (!s) return;
  const std::string msg = api().GetErrorMessage(s);
  api().ReleaseStatus(s);
  throw std::runtime_error(what + ": " + msg);
}

size_t perSample(const std::vector<int64_t>& shape) {
  size_t n = 1;
  for (size_t d = 1; d < shape.size(); ++d) n *= size_t(std::max<int64_t>(shape[d], 1));
  return n;
}
}  // namespace

struct OnnxModel::Impl {
  OrtSessionOptions* options = nullptr;
  OrtSession* session = nullptr;
  OrtMemoryInfo* memory = nullptr;
  std::string inputName, outputName, file;
  std::vector<int64_t> inputShape, outputShape;
  ~Impl() {
    if (memory) api().ReleaseMemoryInfo(memory);
    if (session) api().ReleaseSession(session);
    if (options) api().ReleaseSessionOptions(options);
  }
};

OnnxModel::OnnxModel(const std::filesystem::path& file, int threads) : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.file = file.string();
  if (!std::filesystem::is_regular_file(file)) throw InputError(m.file, "", "expected an ONNX model file");
  const OrtApi& o = api();
  check(o.CreateSessionOptions(&m.options), m.file);
  if (threads > 0) check(o.SetIntraOpNumThreads(m.options, threads), m.file);
  check(o.SetInterOpNumThreads(m.options, 1), m.file);
  if (OrtStatus* s = o.CreateSession(environment(), m.file.c_str(), m.options, &m.session)) {
    const std::string msg = o.GetErrorMessage(s);
    o.ReleaseStatus(s);
    throw InputError(m.file, "", "expected an ONNX model that ONNX Runtime loads (" + msg.substr(0, msg.find('\n')) + ")");
  }
  size_t inputs = 0, outputs = 0;
  check(o.SessionGetInputCount(m.session, &inputs), m.file);
  check(o.SessionGetOutputCount(m.session, &outputs), m.file);
  if (inputs != 1 || outputs != 1)
    throw InputError(m.file, "", "expected one input and one output, got " + std::to_string(inputs) + " and " + std::to_string(outputs));

  OrtAllocator* alloc = nullptr;
  check(o.GetAllocatorWithDefaultOptions(&alloc), m.file);
  // Name, element type and shape of input or output 0.
  auto describe = [&](bool input, std::string& name, std::vector<int64_t>& shape) {
    char* n = nullptr;
    check(input ? o.SessionGetInputName(m.session, 0, alloc, &n) : o.SessionGetOutputName(m.session, 0, alloc, &n), m.file);
    name = n;
    check(o.AllocatorFree(alloc, n), m.file);
    OrtTypeInfo* info = nullptr;
    check(input ? o.SessionGetInputTypeInfo(m.session, 0, &info) : o.SessionGetOutputTypeInfo(m.session, 0, &info), m.file);
    const OrtTensorTypeAndShapeInfo* t = nullptr;
    check(o.CastTypeInfoToTensorInfo(info, &t), m.file);
    ONNXTensorElementDataType type;
    size_t dims = 0;
    check(o.GetTensorElementType(t, &type), m.file);
    check(o.GetDimensionsCount(t, &dims), m.file);
    shape.resize(dims);
    check(o.GetDimensions(t, shape.data(), dims), m.file);
    o.ReleaseTypeInfo(info);
    if (type != ONNX_TENSOR_ELEMENT_DATA_TYPE_FLOAT)
      throw InputError(m.file, std::string(input ? "input " : "output ") + name, "expected a float32 tensor");
    if (dims < 1) throw InputError(m.file, std::string(input ? "input " : "output ") + name, "expected a batch dimension");
    for (size_t d = 1; d < dims; ++d)
      if (shape[d] < 1)
        throw InputError(m.file, std::string(input ? "input " : "output ") + name,
                         "expected fixed sizes after the batch dimension, dimension " + std::to_string(d) + " is dynamic");
  };
  describe(true, m.inputName, m.inputShape);
  describe(false, m.outputName, m.outputShape);
  check(o.CreateCpuMemoryInfo(OrtArenaAllocator, OrtMemTypeDefault, &m.memory), m.file);
}

OnnxModel::~OnnxModel() = default;

const std::vector<int64_t>& OnnxModel::inputShape() const { return impl_->inputShape; }
const std::vector<int64_t>& OnnxModel::outputShape() const { return impl_->outputShape; }
size_t OnnxModel::inputSize() const { return perSample(impl_->inputShape); }
size_t OnnxModel::outputSize() const { return perSample(impl_->outputShape); }
int64_t OnnxModel::fixedBatch() const { return impl_->inputShape[0] > 0 ? impl_->inputShape[0] : 0; }

void OnnxModel::run(const float* in, size_t count, float* out) {
  Impl& m = *impl_;
  const OrtApi& o = api();
  const size_t inN = inputSize(), outN = outputSize();
  const size_t chunk = fixedBatch() > 0 ? size_t(fixedBatch()) : std::max<size_t>(count, 1);
  std::vector<float> padded;
  const char* inNames[] = {m.inputName.c_str()};
  const char* outNames[] = {m.outputName.c_str()};
  for (size_t start = 0; start < count; start += chunk) {
    const size_t n = std::min(chunk, count - start);
    const float* src = in + start * inN;
    if (n < chunk) {  // a fixed batch: pad the last chunk
      padded.assign(chunk * inN, 0.0f);
      std::memcpy(padded.data(), src, n * inN * sizeof(float));
      src = padded.data();
    }
    std::vector<int64_t> shape = m.inputShape;
    shape[0] = int64_t(chunk);
    OrtValue* x = nullptr;
    OrtValue* y = nullptr;
    check(o.CreateTensorWithDataAsOrtValue(m.memory, const_cast<float*>(src), chunk * inN * sizeof(float), shape.data(),
                                           shape.size(), ONNX_TENSOR_ELEMENT_DATA_TYPE_FLOAT, &x),
          m.file);
    OrtStatus* s = o.Run(m.session, nullptr, inNames, &x, 1, outNames, 1, &y);
    o.ReleaseValue(x);
    check(s, m.file + ": run");
    float* data = nullptr;
    OrtTensorTypeAndShapeInfo* info = nullptr;
    size_t elements = 0;
    check(o.GetTensorMutableData(y, reinterpret_cast<void**>(&data)), m.file);
    check(o.GetTensorTypeAndShape(y, &info), m.file);
    check(o.GetTensorShapeElementCount(info, &elements), m.file);
    o.ReleaseTensorTypeAndShapeInfo(info);
    if (elements != chunk * outN) {
      o.ReleaseValue(y);
      throw std::runtime_error(m.file + ": the output has " + std::to_string(elements) + " values for a batch of " +
                               std::to_string(chunk) + ", expected " + std::to_string(chunk * outN));
    }
    std::memcpy(out + start * outN, data, n * outN * sizeof(float));
    o.ReleaseValue(y);
  }
}

std::string OnnxModel::runtimeVersion() { return OrtGetApiBase()->GetVersionString(); }

}  // namespace knit
