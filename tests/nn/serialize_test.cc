#include "common/nn/serialize.h"

#include <cstring>
#include <sstream>
#include <stdexcept>
#include <string>

#include <gtest/gtest.h>

#include "common/binary_io.h"
#include "tests/nn/test_util.h"

namespace es::nn {
namespace {

Mlp make_mlp(const MlpSpec& spec, uint64_t seed) {
  Mlp mlp(spec);
  Rng rng(seed);
  mlp.init_default(rng);
  return mlp;
}

std::string serialize(const Mlp& mlp) {
  std::ostringstream os;
  write_mlp(os, mlp);
  return os.str();
}

// Runs read_mlp_params on bytes and returns the error message, or "" if it succeeded.
std::string load_error(const std::string& bytes, Mlp& into) {
  std::istringstream is(bytes);
  try {
    read_mlp_params(is, into);
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "";
}

TEST(Serialize, RoundTripIsBitExact) {
  const MlpSpec spec{11, {32, 32}, 3, Activation::kElu, Activation::kTanh};
  Mlp original = make_mlp(spec, 1);
  // Values whose bit patterns would not survive a text or lossy round trip.
  original.params()[0] = -0.0f;
  original.params()[1] = 1e-40f;  // subnormal
  original.params()[2] = std::nextafter(1.0f, 2.0f);
  const std::string bytes = serialize(original);

  Mlp loaded(spec);
  EXPECT_EQ(load_error(bytes, loaded), "");
  EXPECT_EQ(std::memcmp(loaded.params().data(), original.params().data(), sizeof(float) * original.num_params()), 0);

  std::istringstream is(bytes);
  const Mlp built = read_mlp(is);
  EXPECT_EQ(built.spec(), spec);
  EXPECT_EQ(std::memcmp(built.params().data(), original.params().data(), sizeof(float) * original.num_params()), 0);
}

TEST(Serialize, LayoutIsMagicVersionSpecCountParamsCrc) {
  const Mlp mlp = make_mlp(MlpSpec{2, {3}, 1}, 2);
  const std::string bytes = serialize(mlp);
  // magic, version, input, hidden count, 1 hidden width, output, 2 activations, u64 count, params, crc
  ASSERT_EQ(bytes.size(), 4 + 4 + 4 + 4 + 4 + 4 + 8 + 8 + 4 * static_cast<size_t>(mlp.num_params()) + 4);
  EXPECT_EQ(bytes.substr(0, 4), "ESNN");
  uint32_t stored_crc;
  std::memcpy(&stored_crc, bytes.data() + bytes.size() - 4, 4);
  EXPECT_EQ(stored_crc, crc32(bytes.data(), bytes.size() - 4));
  float first;
  std::memcpy(&first, bytes.data() + 40, 4);
  EXPECT_EQ(first, mlp.params()[0]);
}

TEST(Serialize, MismatchedSpecIsRefusedWithBothShapes) {
  const std::string bytes = serialize(make_mlp(MlpSpec{17, {32, 32}, 6}, 3));
  Mlp other(MlpSpec{11, {32, 32}, 3});
  const Vector before = other.params();
  EXPECT_EQ(load_error(bytes, other), "checkpoint: expected MLP 11-32-32-3, found 17-32-32-6");
  EXPECT_EQ(Vector(other.params()), before);

  Mlp deeper(MlpSpec{17, {32, 32, 32}, 6});
  EXPECT_EQ(load_error(bytes, deeper), "checkpoint: expected MLP 17-32-32-32-6, found 17-32-32-6");
}

TEST(Serialize, MismatchedActivationIsRefused) {
  const std::string bytes = serialize(make_mlp(MlpSpec{4, {8}, 2, Activation::kTanh}, 4));
  Mlp relu(MlpSpec{4, {8}, 2, Activation::kRelu});
  const std::string error = load_error(bytes, relu);
  EXPECT_NE(error.find("expected MLP 4-8-2 with relu hidden / identity output activations, found tanh hidden"),
            std::string::npos)
      << error;
}

TEST(Serialize, CorruptParameterByteFailsChecksum) {
  const MlpSpec spec{4, {8}, 2};
  std::string bytes = serialize(make_mlp(spec, 5));
  bytes[50] = static_cast<char>(bytes[50] ^ 0x10);
  Mlp mlp(spec);
  const std::string error = load_error(bytes, mlp);
  EXPECT_NE(error.find("checkpoint: checksum mismatch"), std::string::npos) << error;
  EXPECT_TRUE((mlp.params().array() == 0.0f).all()) << "a failed load must not change the MLP";
}

TEST(Serialize, EverySingleByteCorruptionIsRefused) {
  const MlpSpec spec{3, {5}, 2};
  const std::string bytes = serialize(make_mlp(spec, 6));
  for (size_t i = 0; i < bytes.size(); ++i) {
    for (unsigned char flip : {0x01, 0x80, 0xFF}) {
      std::string corrupt = bytes;
      corrupt[i] = static_cast<char>(corrupt[i] ^ flip);
      Mlp mlp(spec);
      const std::string error = load_error(corrupt, mlp);
      EXPECT_EQ(error.rfind("checkpoint: ", 0), 0u) << "byte " << i << " flip " << int(flip) << ": '" << error << "'";
    }
  }
}

TEST(Serialize, TruncatedStreamIsRefused) {
  const MlpSpec spec{3, {5}, 2};
  const std::string bytes = serialize(make_mlp(spec, 7));
  for (size_t len = 0; len < bytes.size(); ++len) {
    Mlp mlp(spec);
    const std::string error = load_error(bytes.substr(0, len), mlp);
    EXPECT_NE(error.find("checkpoint: truncated stream"), std::string::npos) << "length " << len << ": " << error;
  }
}

TEST(Serialize, WrongMagicAndVersionAreNamed) {
  const MlpSpec spec{3, {5}, 2};
  const std::string bytes = serialize(make_mlp(spec, 8));
  Mlp mlp(spec);
  std::string bad_magic = bytes;
  bad_magic[0] = 'X';
  EXPECT_NE(load_error(bad_magic, mlp).find("bad magic"), std::string::npos);
  std::string bad_version = bytes;
  bad_version[4] = 2;
  EXPECT_NE(load_error(bad_version, mlp).find("unsupported format version 2"), std::string::npos);
}

TEST(Serialize, ConsecutiveRecordsInOneStream) {
  const Mlp a = make_mlp(MlpSpec{3, {4}, 1}, 9);
  const Mlp b = make_mlp(MlpSpec{2, {6}, 2}, 10);
  std::stringstream ss;
  write_mlp(ss, a);
  write_mlp(ss, b);
  const Mlp a2 = read_mlp(ss);
  const Mlp b2 = read_mlp(ss);
  EXPECT_EQ(a2.params(), a.params());
  EXPECT_EQ(b2.params(), b.params());
}

TEST(Serialize, WriteFailureThrows) {
  std::ostringstream os;
  os.setstate(std::ios::badbit);
  EXPECT_THROW(write_mlp(os, make_mlp(MlpSpec{2, {2}, 1}, 11)), std::runtime_error);
}

}  // namespace
}  // namespace es::nn
