#include "replay/background_snapshot.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <stdexcept>

#include "replay/snapshot.h"

namespace es {
namespace {

[[noreturn]] void run_child(const std::string& path, const ReplayState& state, pid_t parent, int error_fd) {
  // Dies with the replay: an orphan would go on holding the snapshot's lock and writing its .tmp.
  ::prctl(PR_SET_PDEATHSIG, SIGKILL);
  if (::getppid() != parent) ::_exit(3);
  // Background work: on a machine whose cores the learner and actors keep busy, they go first.
  // A positive increment cannot fail; were it to, the snapshot would still be written, at the replay's priority.
  [[maybe_unused]] const int niceness = ::nice(kSnapshotNiceIncrement);
  int status = 0;
  try {
    write_snapshot(path, state);
  } catch (const std::exception& e) {
    const ssize_t n = ::write(error_fd, e.what(), std::strlen(e.what()));
    status = n >= 0 ? 1 : 2;
  }
  ::_exit(status);  // not exit(): the parent's atexit handlers and destructors (its ZeroMQ context) are its own
}

}  // namespace

void BackgroundSnapshot::start(const std::string& path, const ReplayState& state) {
  if (running()) throw std::logic_error("a background snapshot is already being written");
  int fds[2];
  if (::pipe2(fds, O_CLOEXEC) != 0)
    throw std::runtime_error(path + ": cannot start a background snapshot: pipe: " + std::strerror(errno));
  const pid_t parent = ::getpid();
  started_ = std::chrono::steady_clock::now();
  const pid_t pid = ::fork();
  if (pid < 0) {
    const std::string why = std::strerror(errno);
    ::close(fds[0]);
    ::close(fds[1]);
    throw std::runtime_error(path + ": cannot start a background snapshot: fork: " + why);
  }
  if (pid == 0) {
    ::close(fds[0]);
    run_child(path, state, parent, fds[1]);
  }
  ::close(fds[1]);
  child_ = pid;
  error_pipe_ = fds[0];
  transitions_ = state.buffer.size();
}

std::optional<SnapshotOutcome> BackgroundSnapshot::poll() {
  if (!running()) return std::nullopt;
  int status = 0;
  pid_t done = ::waitpid(child_, &status, WNOHANG);
  while (done < 0 && errno == EINTR) done = ::waitpid(child_, &status, WNOHANG);
  if (done == 0) return std::nullopt;
  SnapshotOutcome outcome{.transitions = transitions_,
                          .seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - started_).count()};
  // The child has ended, so its message (if any) is all in the pipe.
  char message[4096];
  const ssize_t n = ::read(error_pipe_, message, sizeof message);
  if (done < 0) outcome.error = std::string("lost its child: ") + std::strerror(errno);
  else if (WIFEXITED(status) && WEXITSTATUS(status) == 0) outcome.error.clear();
  else if (n > 0) outcome.error.assign(message, static_cast<size_t>(n));
  else if (WIFSIGNALED(status)) outcome.error = std::string("its writer died of ") + ::strsignal(WTERMSIG(status));
  else outcome.error = "its writer exited with status " + std::to_string(WEXITSTATUS(status));
  ::close(error_pipe_);
  error_pipe_ = -1;
  child_ = -1;
  return outcome;
}

void BackgroundSnapshot::cancel() {
  if (!running()) return;
  ::kill(child_, SIGKILL);
  int status = 0;
  while (::waitpid(child_, &status, 0) < 0 && errno == EINTR) {
  }
  ::close(error_pipe_);
  error_pipe_ = -1;
  child_ = -1;
}

}  // namespace es
