#include "common/nn/serialize.h"

#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "common/nn/binary_io.h"

namespace es::nn {
namespace {

constexpr uint32_t kMlpMagic = 0x4E4E5345;  // "ESNN" in file byte order
constexpr uint32_t kMlpVersion = 1;
constexpr char kFormat[] = "checkpoint";
// Bounds a corrupt header must not get past, so that it cannot make the reader allocate absurd amounts.
constexpr uint32_t kMaxHidden = 1024;

struct Stored {
  MlpSpec spec;
  std::vector<float> params;
};

Activation read_activation(detail::ChecksummedReader& r, const char* what) {
  const auto code = r.field<uint32_t>(what);
  if (code > static_cast<uint32_t>(Activation::kTanh)) {
    r.fail(std::string("unknown ") + what + " code " + std::to_string(code));
  }
  return static_cast<Activation>(code);
}

// Reads and validates the whole record, checksum included, before the caller compares specs, so that a corrupt
// file is reported as corrupt rather than as a spec mismatch.
Stored read_stored(std::istream& is) {
  detail::ChecksummedReader r(is, kFormat);
  if (r.field<uint32_t>("magic") != kMlpMagic) r.fail("bad magic (not an MLP checkpoint)");
  const auto version = r.field<uint32_t>("version");
  if (version != kMlpVersion) {
    r.fail("unsupported format version " + std::to_string(version) + " (expected " + std::to_string(kMlpVersion) + ")");
  }
  Stored s;
  s.spec.input_dim = r.field<int32_t>("input dim");
  const auto num_hidden = r.field<uint32_t>("hidden layer count");
  if (num_hidden > kMaxHidden) r.fail("corrupt header: " + std::to_string(num_hidden) + " hidden layers");
  s.spec.hidden.resize(num_hidden);
  for (int& h : s.spec.hidden) h = r.field<int32_t>("hidden width");
  s.spec.output_dim = r.field<int32_t>("output dim");
  s.spec.hidden_activation = read_activation(r, "hidden activation");
  s.spec.output_activation = read_activation(r, "output activation");
  const auto count = r.field<uint64_t>("parameter count");
  int expected = 0;
  try {
    expected = parameter_count(s.spec);
  } catch (const std::invalid_argument& e) {
    r.fail(std::string("corrupt header: ") + e.what());
  }
  if (count != static_cast<uint64_t>(expected)) {
    r.fail("corrupt header: " + std::to_string(count) + " parameters stored for MLP " + to_string(s.spec) +
           ", which has " + std::to_string(expected));
  }
  s.params.resize(count);
  r.bytes(s.params.data(), sizeof(float) * count, "parameters");
  r.verify_checksum();
  return s;
}

}  // namespace

void write_mlp(std::ostream& os, const Mlp& mlp) {
  const MlpSpec& spec = mlp.spec();
  detail::ChecksummedWriter w(os, kFormat);
  w.field(kMlpMagic);
  w.field(kMlpVersion);
  w.field(static_cast<int32_t>(spec.input_dim));
  w.field(static_cast<uint32_t>(spec.hidden.size()));
  for (int h : spec.hidden) w.field(static_cast<int32_t>(h));
  w.field(static_cast<int32_t>(spec.output_dim));
  w.field(static_cast<uint32_t>(spec.hidden_activation));
  w.field(static_cast<uint32_t>(spec.output_activation));
  w.field(static_cast<uint64_t>(mlp.num_params()));
  w.bytes(mlp.params().data(), sizeof(float) * static_cast<size_t>(mlp.num_params()));
  w.finish();
}

void read_mlp_params(std::istream& is, Mlp& mlp) {
  const Stored s = read_stored(is);
  const MlpSpec& want = mlp.spec();
  if (to_string(s.spec) != to_string(want)) {
    throw std::runtime_error(std::string(kFormat) + ": expected MLP " + to_string(want) + ", found " +
                             to_string(s.spec));
  }
  if (s.spec.hidden_activation != want.hidden_activation || s.spec.output_activation != want.output_activation) {
    auto describe = [](const MlpSpec& spec) {
      return std::string(to_string(spec.hidden_activation)) + " hidden / " +
             std::string(to_string(spec.output_activation)) + " output";
    };
    throw std::runtime_error(std::string(kFormat) + ": expected MLP " + to_string(want) + " with " + describe(want) +
                             " activations, found " + describe(s.spec));
  }
  mlp.params() = Eigen::Map<const Vector>(s.params.data(), static_cast<Eigen::Index>(s.params.size()));
}

Mlp read_mlp(std::istream& is) {
  const Stored s = read_stored(is);
  Mlp mlp(s.spec);
  mlp.params() = Eigen::Map<const Vector>(s.params.data(), static_cast<Eigen::Index>(s.params.size()));
  return mlp;
}

}  // namespace es::nn
