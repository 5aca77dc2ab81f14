// The factory, model lookup and error reporting of the env interface.

#include <gtest/gtest.h>

#include <array>
#include <cstdlib>
#include <limits>
#include <optional>
#include <string>
#include <utility>
#include <vector>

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
  EXPECT_EQ(ids, (std::vector<std::string>{"Hopper-v2", "Hopper-v3", "Hopper-v4", "Walker2d-v2", "Walker2d-v3",
                                           "Walker2d-v4", "HalfCheetah-v2", "HalfCheetah-v3", "HalfCheetah-v4",
                                           "Ant-v2", "Ant-v3", "Humanoid-v2", "Humanoid-v3",
                                           "HumanoidStandup-v2"}));
  for (const std::string& id : ids) {
    auto env = make_env(id);
    EXPECT_EQ(env->spec().id, id);
  }
}

// Later versions registered under one task: same observations and rewards, bit for bit, as the v2 id.
TEST(EnvRegistry, VersionsShareSemantics) {
  const std::pair<const char*, const char*> aliases[] = {
      {"Hopper-v3", "Hopper-v2"},           {"Hopper-v4", "Hopper-v2"},      {"Walker2d-v3", "Walker2d-v2"},
      {"Walker2d-v4", "Walker2d-v2"},       {"HalfCheetah-v3", "HalfCheetah-v2"},
      {"HalfCheetah-v4", "HalfCheetah-v2"}, {"Ant-v3", "Ant-v2"},             {"Humanoid-v3", "Humanoid-v2"}};
  for (const auto& [alias, v2_id] : aliases) {
    SCOPED_TRACE(alias);
    auto v2 = make_env(v2_id);
    auto other = make_env(alias);
    const int n = v2->spec().obs_dim;
    ASSERT_EQ(other->spec().obs_dim, n);
    Rng r2(11), r3(11), actions(12);
    std::vector<double> o2(n), o3(n), a(v2->spec().act_dim);
    v2->reset(r2, o2);
    other->reset(r3, o3);
    EXPECT_EQ(o2, o3);
    for (int t = 0; t < 20; ++t) {
      for (double& x : a) x = actions.uniform(-0.4, 0.4);
      const StepResult s2 = v2->step(a, o2);
      const StepResult s3 = other->step(a, o3);
      ASSERT_EQ(o2, o3);
      ASSERT_EQ(s2.reward, s3.reward);
      ASSERT_EQ(s2.terminated, s3.terminated);
      if (s2.terminated) break;
    }
  }
}

TEST(EnvRegistry, UnknownIdListsTheKnownOnes) {
  const std::string msg = message_of<std::invalid_argument>([] { make_env("Foo-v2"); });
  EXPECT_TRUE(Contains(msg, "unknown env 'Foo-v2'"));
  for (const std::string& id : known_envs()) EXPECT_TRUE(Contains(msg, id));
  EXPECT_THROW(make_env("hopper-v2"), std::invalid_argument) << "ids are case-sensitive, like Gym's";
}

TEST(EnvRegistry, DifferentTasksUnderLaterVersionsAreUnknown) {
  // Ant-v4 observes 27 values without contact forces, Humanoid-v4 drops the impact cost, and HumanoidStandup has
  // no v3: serving v2 under those names would silently mix up benchmark numbers.
  for (const char* id : {"Ant-v4", "Humanoid-v4", "HumanoidStandup-v3", "Ant-v5", "Walker2d-v5"}) {
    EXPECT_TRUE(Contains(message_of<std::invalid_argument>([&] { make_env(id); }), "known: Hopper-v2")) << id;
  }
}

TEST(EnvModelLookup, ObservedBodyCountIsChecked) {
  // Ant observes a slice per body, so a model with the right joints but an extra body is refused.
  std::string xml = read_file(model_path(EnvOptions{}, "ant.xml"));
  const std::string anchor = "<body name=\"torso\" pos=\"0 0 0.75\">";
  const auto at = xml.find(anchor);
  ASSERT_NE(at, std::string::npos);
  xml.insert(at, "<body name=\"post\" pos=\"5 0 0\"><geom type=\"sphere\" size=\"0.1\"/></body>");
  TempDir dir;
  write_file(dir.path() / "ant_with_post.xml", xml);
  const std::string msg = message_of<std::runtime_error>([&] {
    make_env("Ant-v2", path_options(dir.path() / "ant_with_post.xml"));
  });
  EXPECT_TRUE(Contains(msg, "nbody=15"));
  EXPECT_TRUE(Contains(msg, "nbody=14"));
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

// The digest processes compare at the handshake: the same for the same model and options (also when written
// elsewhere), different when the model or an option that changes transitions differs.
TEST(EnvDigest, TellsApartWhatStepsDifferentlyAndNothingElse) {
  const uint32_t hopper = make_env("Hopper-v2")->spec().digest;
  EXPECT_NE(hopper, 0u);
  EXPECT_EQ(make_env("Hopper-v2")->spec().digest, hopper);
  TempDir copy;
  write_file(copy.path() / "hopper.xml", default_hopper_xml());
  EXPECT_EQ(make_env("Hopper-v2", dir_options(copy.path()))->spec().digest, hopper) << "the same model elsewhere";

  std::string xml = default_hopper_xml();
  const auto at = xml.find("friction=\"2.0\"");
  ASSERT_NE(at, std::string::npos);
  xml.replace(at, 14, "friction=\"1.9\"");
  TempDir other;
  write_file(other.path() / "hopper.xml", xml);
  EXPECT_NE(make_env("Hopper-v2", dir_options(other.path()))->spec().digest, hopper) << "a foot's friction";
  EXPECT_NE(make_env("Hopper-v2", EnvOptions{.reset_noise_scale = 0.1})->spec().digest, hopper);
  EXPECT_NE(make_env("Ant-v2", EnvOptions{.contact_forces = true})->spec().digest, make_env("Ant-v2")->spec().digest);
  EXPECT_NE(make_env("Walker2d-v2")->spec().digest, hopper);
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
