#pragma once
// Env digests (env::EnvSpec::digest) in words: what a handshake, a checkpoint and a replay snapshot say when the
// env that wrote something and the env of this process differ. Two digests are compared only when both are known
// (not 0).

#include <cstdint>
#include <string>
#include <string_view>

namespace es {

// What differing digests of one env id mean, for the messages that report them.
constexpr std::string_view kEnvChangeCauses =
    "the same env id stepping differently: another model file, --contact-forces, or MuJoCo build";

// 8 hex digits, as logs and refusals show a digest.
std::string digest_hex(uint32_t digest);
// Whether both digests are known and differ.
inline bool digests_differ(uint32_t a, uint32_t b) { return a != 0 && b != 0 && a != b; }
// "<what> comes from an env of digest <saved>, this process's has <current> (<causes>)": the first half of a
// refusal to resume, or of the warning when --accept-env-change lets it.
std::string env_change(const std::string& what, uint32_t saved, uint32_t current);

}  // namespace es
