// The factory, model lookup and error reporting of the env interface.

#include <gtest/gtest.h>

#include <array>
#include <cstdlib>
#include <limits>
#include <optional>
#include <string>

#include "common/env/env.h"
#include "tests/env/test_util.h"

namespace es::env {
namespace {

using testing::dir_options;
using testing::make_hopper;
using testing::path_options;
using testing::read_file;
using testing::TempDir;
using testing::write_file;

::testing::AssertionResult Contains(const std::string& text, const std::string& part) {
  if (text.find(part) != std::string::npos) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << "\"" << text << "\" does not contain \"" << part << "\"";
}

// The message of the exception of type E that f throws; fails the test if it throws nothing or something else.
template <class E, class F>
std::string message_of(F&& f) {
  try {
    f();
  } catch (const E& e) {
    return e.what();
  } catch (const std::exception& e) {
    ADD_FAILURE() << "threw the wrong exception type: " << e.what();
    return {};
  }
  ADD_FAILURE() << "did not throw";
  return {};
}

std::string default_hopper_xml() { return read_file(model_path(EnvOptions{}, "hopper.xml")); }

// Sets an environment variable for the scope, restoring the old value after.
class ScopedEnvVar {
 public:
  ScopedEnvVar(const char* name, const std::string& value) : name_(name) {
    if (const char* old = std::getenv(name)) old_ = old;
    ::setenv(name, value.c_str(), 1);
  }
  ~ScopedEnvVar() {
    if (old_) {
      ::setenv(name_, old_->c_str(), 1);
    } else {
      ::unsetenv(name_);
    }
  }
  ScopedEnvVar(const ScopedEnvVar&) = delete;
  ScopedEnvVar& operator=(const ScopedEnvVar&) = delete;

 private:
  const char* name_;
  std::optional<std::string> old_;
};

TEST(EnvRegistry, KnownEnvsAllBuild) {
  const std::vector<std::string> ids = known_envs();
  EXPECT_EQ(ids, (std::vector<std::string>{"Hopper-v2", "Hopper-v3", "Hopper-v4"}));
  for (const std::string& id : ids) {
    auto env = make_env(id);
    EXPECT_EQ(env->spec().id, id);
    EXPECT_EQ(env->spec().obs_dim, 11);
    EXPECT_EQ(env->spec().act_dim, 3);
  }
}

TEST(EnvRegistry, VersionsShareSemantics) {
  auto v2 = make_env("Hopper-v2");
  auto v3 = make_env("Hopper-v3");
  Rng r2(11), r3(11);
  std::array<double, 11> o2, o3;
  v2->reset(r2, o2);
  v3->reset(r3, o3);
  EXPECT_EQ(o2, o3);
  const std::array a = {0.2, -0.7, 0.4};
  for (int t = 0; t < 20; ++t) {
    const StepResult s2 = v2->step(a, o2);
    const StepResult s3 = v3->step(a, o3);
    ASSERT_EQ(o2, o3);
    ASSERT_EQ(s2.reward, s3.reward);
    if (s2.terminated) break;
  }
}

TEST(EnvRegistry, UnknownIdListsTheKnownOnes) {
  const std::string msg = message_of<std::invalid_argument>([] { make_env("Foo-v2"); });
  EXPECT_TRUE(Contains(msg, "unknown env 'Foo-v2'"));
  EXPECT_TRUE(Contains(msg, "Hopper-v2"));
  EXPECT_TRUE(Contains(msg, "Hopper-v4"));
  EXPECT_THROW(make_env("hopper-v2"), std::invalid_argument) << "ids are case-sensitive, like Gym's";
}

TEST(EnvModelLookup, MissingFileNamesThePath) {
  const std::string path = "/nonexistent/es-rl/hopper.xml";
  const std::string msg = message_of<std::runtime_error>([&] { make_env("Hopper-v2", path_options(path)); });
  EXPECT_TRUE(Contains(msg, path));
  EXPECT_TRUE(Contains(msg, "no such file"));
  EXPECT_TRUE(Contains(msg, "FILE_NOT_FOUND")) << "MuJoCo's own error text is kept";
}

TEST(EnvModelLookup, MalformedFileReportsMuJoCoError) {
  TempDir dir;
  const auto path = dir.path() / "garbage.xml";
  write_file(path, "<mujoco><worldbody><body name='torso'><geom type=\"capsule\" </worldbody");
  const std::string msg = message_of<std::runtime_error>([&] { make_env("Hopper-v2", path_options(path)); });
  EXPECT_TRUE(Contains(msg, path.string()));
  EXPECT_TRUE(Contains(msg, "XML"));
  EXPECT_FALSE(Contains(msg, "no such file"));
}

TEST(EnvModelLookup, InvalidModelReportsCompilerError) {
  TempDir dir;
  const auto path = dir.path() / "invalid.xml";
  write_file(path, "<mujoco><worldbody><body><geom type='capsule' size='0.1' fromto='0 0 0 0 0 0'/></body>"
                   "</worldbody></mujoco>");
  const std::string msg = message_of<std::runtime_error>([&] { make_env("Hopper-v2", path_options(path)); });
  EXPECT_TRUE(Contains(msg, path.string()));
  EXPECT_TRUE(Contains(msg, "fromto"));
}

TEST(EnvModelLookup, WrongDimensionsAreRejected) {
  TempDir dir;
  const auto path = dir.path() / "slider.xml";
  write_file(path, "<mujoco><worldbody><body><joint type='slide'/><geom size='0.1'/></body></worldbody></mujoco>");
  const std::string msg = message_of<std::runtime_error>([&] { make_env("Hopper-v2", path_options(path)); });
  EXPECT_TRUE(Contains(msg, path.string()));
  EXPECT_TRUE(Contains(msg, "nq=1 nv=1 nu=0"));
  EXPECT_TRUE(Contains(msg, "nq=6 nv=6 nu=3"));
}

TEST(EnvModelLookup, ModelDirOption) {
  TempDir empty;
  const std::string msg = message_of<std::runtime_error>([&] { make_env("Hopper-v2", dir_options(empty.path())); });
  EXPECT_TRUE(Contains(msg, (empty.path() / "hopper.xml").string()));

  TempDir dir;
  write_file(dir.path() / "hopper.xml", default_hopper_xml());
  EXPECT_NO_THROW(make_env("Hopper-v2", dir_options(dir.path())));
}

TEST(EnvModelLookup, EnvironmentVariableIsTheFallback) {
  TempDir dir;
  write_file(dir.path() / "hopper.xml", default_hopper_xml());
  {
    ScopedEnvVar var("ES_MODEL_DIR", "/nonexistent/es-rl-models");
    EXPECT_EQ(model_dir(EnvOptions{}), "/nonexistent/es-rl-models");
    const std::string msg = message_of<std::runtime_error>([] { make_env("Hopper-v2"); });
    EXPECT_TRUE(Contains(msg, "/nonexistent/es-rl-models/hopper.xml"));
    EXPECT_NO_THROW(make_env("Hopper-v2", dir_options(dir.path()))) << "the option wins over the variable";
    EXPECT_NO_THROW(make_env("Hopper-v2", path_options(dir.path() / "hopper.xml")));
  }
  {
    ScopedEnvVar var("ES_MODEL_DIR", dir.path());
    EXPECT_NO_THROW(make_env("Hopper-v2"));
  }
}

TEST(EnvModelLookup, CustomModelIsTheExtensionPoint) {
  // A modified Hopper (here: a less grippy foot) runs under the same task as long as its dimensions match.
  std::string xml = default_hopper_xml();
  const std::string from = "friction=\"2.0\"";
  const auto at = xml.find(from);
  ASSERT_NE(at, std::string::npos);
  xml.replace(at, from.size(), "friction=\"1.5\"");
  TempDir dir;
  write_file(dir.path() / "slippery_hopper.xml", xml);
  Hopper env("Hopper-v2", path_options(dir.path() / "slippery_hopper.xml"));
  const int foot = mj_name2id(env.model(), mjOBJ_GEOM, "foot_geom");
  EXPECT_DOUBLE_EQ(env.model()->geom_friction[3 * foot], 1.5);
}

TEST(EnvErrors, MuJoCoErrorsThrowInsteadOfExiting) {
  // Also after a failed load, which goes through MuJoCo's own compiler error handling.
  EXPECT_THROW(make_env("Hopper-v2", path_options("/nonexistent.xml")), std::runtime_error);
  const std::string msg = message_of<std::runtime_error>([] { mju_error("deliberate test error"); });
  EXPECT_TRUE(Contains(msg, "deliberate test error"));
}

TEST(EnvErrors, WrongActionSizeThrows) {
  auto env = make_env("Hopper-v2");
  Rng rng(0);
  std::array<double, 11> obs;
  env->reset(rng, obs);
  const std::string msg =
      message_of<std::invalid_argument>([&] { env->step(std::array{0.0, 0.0}, obs); });
  EXPECT_TRUE(Contains(msg, "expected 3"));
  EXPECT_TRUE(Contains(msg, "has 2"));
  EXPECT_THROW(env->step(std::array{0.0, 0.0, 0.0, 0.0}, obs), std::invalid_argument);
  EXPECT_THROW(env->step(std::span<const double>{}, obs), std::invalid_argument);
  // The env is still usable after a rejected call.
  EXPECT_NO_THROW(env->step(std::array{0.0, 0.0, 0.0}, obs));
}

TEST(EnvErrors, NonFiniteActionThrows) {
  auto env = make_env("Hopper-v2");
  Rng rng(0);
  std::array<double, 11> obs;
  env->reset(rng, obs);
  constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  constexpr double kInf = std::numeric_limits<double>::infinity();
  const std::string msg = message_of<std::invalid_argument>([&] { env->step(std::array{0.0, kNaN, 0.0}, obs); });
  EXPECT_TRUE(Contains(msg, "action[1]"));
  EXPECT_THROW(env->step(std::array{kInf, 0.0, 0.0}, obs), std::invalid_argument);
}

TEST(EnvErrors, WrongBufferSizesThrow) {
  auto env = make_hopper();
  Rng rng(0);
  std::array<double, 10> small;
  std::array<double, 11> obs;
  EXPECT_THROW(env->reset(rng, small), std::invalid_argument);
  env->reset(rng, obs);
  EXPECT_THROW(env->step(std::array{0.0, 0.0, 0.0}, small), std::invalid_argument);
  EXPECT_THROW(env->observe(small), std::invalid_argument);
  const std::array<double, 6> six{};
  const std::array<double, 5> five{};
  EXPECT_THROW(env->set_state(five, six), std::invalid_argument);
  EXPECT_THROW(env->set_state(six, five), std::invalid_argument);
}

TEST(EnvErrors, StepBeforeResetThrows) {
  auto env = make_env("Hopper-v2");
  std::array<double, 11> obs;
  EXPECT_THROW(env->step(std::array{0.0, 0.0, 0.0}, obs), std::logic_error);
}

TEST(EnvErrors, NonFiniteNoiseScaleThrows) {
  EXPECT_THROW(make_env("Hopper-v2", testing::noise_options(std::numeric_limits<double>::quiet_NaN())),
               std::invalid_argument);
  EXPECT_THROW(make_env("Hopper-v2", testing::noise_options(std::numeric_limits<double>::infinity())),
               std::invalid_argument);
}

}  // namespace
}  // namespace es::env
