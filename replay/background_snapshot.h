#pragma once
// A replay snapshot written by a forked child from its copy-on-write image of the state, so the serving thread
// goes on answering while gigabytes go to disk (a full Humanoid buffer is 3 GB). The image is the state at the
// fork, whole and consistent. The child touches nothing but the state and the file (no sockets, no logger), and
// dies with the thread that started it (PR_SET_PDEATHSIG; es-replay serves on its main thread): a replay killed
// mid-snapshot leaves the previous file whole, as a synchronous write would. The child runs niced by
// kSnapshotNiceIncrement below the replay. At most one is written at a time. Not thread-safe.

#include <sys/types.h>

#include <chrono>
#include <cstdint>
#include <optional>
#include <string>

#include "replay/replay_state.h"

namespace es {

inline constexpr int kSnapshotNiceIncrement = 10;

struct SnapshotOutcome {
  std::string error;  // empty when the snapshot was written
  int64_t transitions = 0;
  double seconds = 0;  // from the fork to the child's end
};

class BackgroundSnapshot {
 public:
  BackgroundSnapshot() = default;
  BackgroundSnapshot(const BackgroundSnapshot&) = delete;
  BackgroundSnapshot& operator=(const BackgroundSnapshot&) = delete;
  ~BackgroundSnapshot() { cancel(); }

  // Starts writing state to path (write_snapshot) in a child. Throws std::runtime_error, with nothing started,
  // when the process cannot fork (no memory for the child, say). Call only while !running().
  void start(const std::string& path, const ReplayState& state);
  bool running() const { return child_ > 0; }
  // The outcome of a snapshot whose child has ended, once; never blocks.
  std::optional<SnapshotOutcome> poll();
  // Kills a snapshot still being written (the previous file stays whole) and waits for its child.
  void cancel();

 private:
  pid_t child_ = -1;
  int error_pipe_ = -1;  // read end: the child writes its error message here
  int64_t transitions_ = 0;
  std::chrono::steady_clock::time_point started_;
};

}  // namespace es
