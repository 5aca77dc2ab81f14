#include "common/env/mujoco_env.h"

#include <spdlog/spdlog.h>

#include "common/binary_io.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <limits>
#include <mutex>
#include <stdexcept>
#include <vector>

#include "common/env/physics_reset.h"

#ifndef ES_ENV_DEFAULT_MODEL_DIR
#error "ES_ENV_DEFAULT_MODEL_DIR must be defined by the build (common/env/CMakeLists.txt)"
#endif

namespace es::env {
namespace {

// MuJoCo's default error handler calls exit(); throwing instead lets a bad model or a failed call surface as an
// ordinary exception. The unwinding passes through MuJoCo's C frames, which carry unwind tables on x86-64.
[[noreturn]] void throw_mujoco_error(const char* message) {
  throw std::runtime_error(std::string("MuJoCo error: ") + message);
}

// The default prints to stdout and appends to MUJOCO_LOG.TXT in the working directory.
void log_mujoco_warning(const char* message) { spdlog::warn("MuJoCo warning: {}", message); }

// The handlers are process-wide globals: set them once, before the first model is loaded.
void install_mujoco_handlers() {
  static std::once_flag once;
  std::call_once(once, [] {
    mju_user_error = throw_mujoco_error;
    mju_user_warning = log_mujoco_warning;
  });
}

std::string trimmed(const char* text) {
  std::string s(text);
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.back()))) s.pop_back();
  return s;
}

mjModel* load_model(const std::string& path, const std::string& id) {
  // mj_loadXML keeps the last parsed model in process-wide state (for mj_saveLastXML); loads are rare, so
  // serialize them rather than rely on its internal locking.
  static std::mutex load_mutex;
  char error[1024] = "";
  mjModel* model = nullptr;
  {
    std::lock_guard lock(load_mutex);
    model = mj_loadXML(path.c_str(), nullptr, error, sizeof error);
  }
  if (model == nullptr) {
    std::string message = id + ": cannot load model '" + path + "': " + trimmed(error);
    std::error_code ec;
    if (!std::filesystem::exists(path, ec)) {
      message += " (no such file; set EnvOptions::model_path or model_dir, or $ES_MODEL_DIR)";
    }
    throw std::runtime_error(message);
  }
  if (error[0] != '\0') spdlog::warn("{}: model '{}' loaded with a warning: {}", id, path, trimmed(error));
  return model;
}

bool any_bad_state_warning(const mjData* d) {
  return d->warning[mjWARN_BADQPOS].number > 0 || d->warning[mjWARN_BADQVEL].number > 0 ||
         d->warning[mjWARN_BADQACC].number > 0;
}

void clear_bad_state_warnings(mjData* d) {
  d->warning[mjWARN_BADQPOS].number = 0;
  d->warning[mjWARN_BADQVEL].number = 0;
  d->warning[mjWARN_BADQACC].number = 0;
}

}  // namespace

std::string model_dir(const EnvOptions& options) {
  if (!options.model_dir.empty()) return options.model_dir;
  if (const char* dir = std::getenv("ES_MODEL_DIR"); dir != nullptr && dir[0] != '\0') return dir;
  return ES_ENV_DEFAULT_MODEL_DIR;
}

std::string model_path(const EnvOptions& options, const std::string& file_name) {
  if (!options.model_path.empty()) return options.model_path;
  return (std::filesystem::path(model_dir(options)) / file_name).string();
}

MujocoEnv::MujocoEnv(std::string id, const TaskConfig& config, const EnvOptions& options)
    : frame_skip_(config.frame_skip),
      reset_noise_scale_(options.reset_noise_scale < 0 ? config.reset_noise_scale : options.reset_noise_scale),
      velocity_noise_(config.velocity_noise),
      contact_forces_(options.contact_forces) {
  if (!(reset_noise_scale_ >= 0 && std::isfinite(reset_noise_scale_))) {
    throw std::invalid_argument(id + ": reset_noise_scale must be finite");
  }
  if (frame_skip_ < 1 || config.max_episode_steps < 1) {
    throw std::invalid_argument(id + ": frame_skip and max_episode_steps must be positive");
  }
  install_mujoco_handlers();

  const std::string path = model_path(options, config.model_file);
  model_.reset(load_model(path, id));
  const mjModel* m = model_.get();
  if (m->nq != config.nq || m->nv != config.nv || m->nu != config.nu) {
    throw std::runtime_error(id + ": model '" + path + "' has nq=" + std::to_string(m->nq) +
                             " nv=" + std::to_string(m->nv) + " nu=" + std::to_string(m->nu) + ", the task needs nq=" +
                             std::to_string(config.nq) + " nv=" + std::to_string(config.nv) +
                             " nu=" + std::to_string(config.nu));
  }
  if (config.nbody != 0 && m->nbody != config.nbody) {
    throw std::runtime_error(id + ": model '" + path + "' has nbody=" + std::to_string(m->nbody) +
                             ", the task needs nbody=" + std::to_string(config.nbody) + " (it observes every body)");
  }
  data_.reset(mj_makeData(m));
  if (!data_) throw std::runtime_error(id + ": mj_makeData failed for '" + path + "'");

  spec_.id = std::move(id);
  spec_.obs_dim = config.obs_dim;
  spec_.act_dim = m->nu;
  spec_.max_episode_steps = config.max_episode_steps;
  spec_.dt = m->opt.timestep * frame_skip_;
  constexpr double kInf = std::numeric_limits<double>::infinity();
  for (int i = 0; i < m->nu; ++i) {
    const bool limited = m->actuator_ctrllimited[i] != 0;
    spec_.action_low.push_back(limited ? m->actuator_ctrlrange[2 * i] : -kInf);
    spec_.action_high.push_back(limited ? m->actuator_ctrlrange[2 * i + 1] : kInf);
  }
  spec_.digest = digest_of(m);
}

uint32_t MujocoEnv::digest_of(const mjModel* m) const {
  std::vector<char> mjb(static_cast<size_t>(mj_sizeModel(m)));
  mj_saveModel(m, nullptr, mjb.data(), static_cast<int>(mjb.size()));
  uint32_t crc = crc32(mjb.data(), mjb.size());
  const auto fold = [&](const auto& value) { crc = crc32(&value, sizeof value, crc); };
  fold(frame_skip_);
  fold(reset_noise_scale_);
  fold(contact_forces_);
  return crc;
}

void MujocoEnv::check_obs_size(std::span<double> obs) const {
  if (obs.size() != static_cast<size_t>(spec_.obs_dim)) {
    throw std::invalid_argument(spec_.id + ": observation buffer has " + std::to_string(obs.size()) +
                                " entries, expected " + std::to_string(spec_.obs_dim));
  }
}

void MujocoEnv::reset(Rng& rng, std::span<double> obs) {
  check_obs_size(obs);
  const mjModel* m = model_.get();
  mjData* d = data_.get();
  reset_physics(m, d);
  // Same draw order as Gym: all qpos noise, then all qvel noise.
  const double s = reset_noise_scale_;
  for (int i = 0; i < m->nq; ++i) d->qpos[i] = m->qpos0[i] + rng.uniform(-s, s);
  for (int i = 0; i < m->nv; ++i) {
    d->qvel[i] = velocity_noise_ == VelocityNoise::kUniform ? rng.uniform(-s, s) : s * rng.normal();
  }
  mj_forward(m, d);
  elapsed_steps_ = 0;
  episode_active_ = true;
  write_observation(obs);
}

StepResult MujocoEnv::step(std::span<const double> action, std::span<double> obs) {
  if (!episode_active_) {
    throw std::logic_error(spec_.id + ": step() needs an active episode; call reset() first and after every "
                           "terminated or truncated step");
  }
  if (action.size() != static_cast<size_t>(spec_.act_dim)) {
    throw std::invalid_argument(spec_.id + ": action has " + std::to_string(action.size()) + " entries, expected " +
                                std::to_string(spec_.act_dim));
  }
  check_obs_size(obs);
  for (size_t i = 0; i < action.size(); ++i) {
    // MuJoCo would silently zero all controls on a non-finite one; refuse it instead.
    if (!std::isfinite(action[i])) {
      throw std::invalid_argument(spec_.id + ": action[" + std::to_string(i) + "] is not finite");
    }
  }

  const mjModel* m = model_.get();
  mjData* d = data_.get();
  std::copy(action.begin(), action.end(), d->ctrl);
  x_before_ = progress_x();
  // Inactive until the step completes, so an exception thrown by MuJoCo mid-step forces a reset.
  episode_active_ = false;
  clear_bad_state_warnings(d);
  for (int i = 0; i < frame_skip_; ++i) mj_step(m, d);
  if (contact_forces_) mj_rnePostConstraint(m, d);
  ++elapsed_steps_;

  StepResult result;
  if (any_bad_state_warning(d)) {
    // MuJoCo met a NaN or huge state and reset the data mid-step: the transition is not a physical one, so it
    // earns nothing and ends the episode.
    result.reward = 0.0;
    result.terminated = true;
  } else {
    result.reward = reward(action);
    result.terminated = !healthy();
  }
  result.truncated = !result.terminated && elapsed_steps_ >= spec_.max_episode_steps;
  episode_active_ = !result.terminated && !result.truncated;
  write_observation(obs);
  return result;
}

void MujocoEnv::set_state(std::span<const double> qpos, std::span<const double> qvel) {
  const mjModel* m = model_.get();
  if (qpos.size() != static_cast<size_t>(m->nq) || qvel.size() != static_cast<size_t>(m->nv)) {
    throw std::invalid_argument(spec_.id + ": set_state got " + std::to_string(qpos.size()) + " qpos and " +
                                std::to_string(qvel.size()) + " qvel entries, expected " + std::to_string(m->nq) +
                                " and " + std::to_string(m->nv));
  }
  mjData* d = data_.get();
  std::copy(qpos.begin(), qpos.end(), d->qpos);
  std::copy(qvel.begin(), qvel.end(), d->qvel);
  mj_forward(m, d);
}

void MujocoEnv::observe(std::span<double> obs) const {
  check_obs_size(obs);
  write_observation(obs);
}

}  // namespace es::env
