#include "common/policy_file.h"

#include <optional>
#include <vector>

#include "common/binary_io.h"

namespace es {
namespace {

constexpr std::string_view kMagic = "ESPOLICY";
constexpr uint32_t kVersion = 1;

void floats(BinaryWriter& w, const Vector& v) { w.bytes(v.data(), sizeof(float) * static_cast<size_t>(v.size())); }

Vector floats(BinaryReader& r, size_t n, const char* what) {
  Vector v(static_cast<Eigen::Index>(n));
  r.bytes(v.data(), sizeof(float) * n, what);
  return v;
}

PolicyFile read_payload(BinaryReader& r) {
  std::string env_id = r.string("env id");
  const auto layers = r.pod<uint32_t>("layer count");
  if (layers < 2 || layers > 64) r.fail("a policy of " + std::to_string(layers) + " layer widths");
  std::vector<int> widths(layers);
  for (int& width : widths) width = r.pod<int32_t>("layer width");
  const auto dim = r.pod<uint32_t>("action dims");
  if (dim == 0 || dim > 4096) r.fail("an action box of " + std::to_string(dim) + " dims");
  std::vector<double> low(dim), high(dim);
  for (double& b : low) b = r.pod<double>("action low");
  for (double& b : high) b = r.pod<double>("action high");
  try {
    Policy policy(policy_spec_from_widths(widths, static_cast<int>(dim)), ActionBox(low, high));
    const auto normalized = r.pod<uint32_t>("input normalization size");
    if (normalized != 0 && normalized != static_cast<uint32_t>(policy.obs_dim()))
      r.fail("input normalization of " + std::to_string(normalized) + " values for " +
             std::to_string(policy.obs_dim()) + " observation values");
    if (normalized != 0) {
      const Vector mean = floats(r, normalized, "input mean");
      policy.normalize_inputs(mean, floats(r, normalized, "input scale"));
    }
    const auto count = r.pod<uint64_t>("parameter count");
    if (count != static_cast<uint64_t>(policy.num_params()))
      r.fail(std::to_string(count) + " parameters for a policy of " + std::to_string(policy.num_params()));
    const Vector params = floats(r, count, "parameters");
    policy.set_params({params.data(), static_cast<size_t>(params.size())});
    return {std::move(env_id), std::move(policy)};
  } catch (const std::invalid_argument& e) {
    r.fail(e.what());
  }
}

}  // namespace

void write_policy_file(const std::string& path, const std::string& env_id, const Policy& policy) {
  write_framed_file(path, kMagic, kVersion, [&](BinaryWriter& w) {
    w.string(env_id);
    const std::vector<int> widths = layer_widths(policy.spec());
    w.pod<uint32_t>(static_cast<uint32_t>(widths.size()));
    for (int width : widths) w.pod<int32_t>(width);
    const ActionBox& box = policy.box();
    w.pod<uint32_t>(static_cast<uint32_t>(box.dim()));
    for (const Vector* bound : {&box.low, &box.high})
      for (float b : *bound) w.pod<double>(b);
    w.pod<uint32_t>(static_cast<uint32_t>(policy.input_mean().size()));
    floats(w, policy.input_mean());
    floats(w, policy.input_scale());
    w.pod<uint64_t>(static_cast<uint64_t>(policy.num_params()));
    floats(w, policy.params());
  });
}

PolicyFile read_policy_file(const std::string& path) {
  std::optional<PolicyFile> file;
  read_framed_file(path, kMagic, kVersion, kVersion, [&](BinaryReader& r, uint32_t) { file = read_payload(r); });
  return std::move(*file);
}

}  // namespace es
