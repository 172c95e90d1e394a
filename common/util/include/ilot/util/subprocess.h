// One way to run a child process: fork + exec of an argv, stdout/stderr inherited, piped or sent
// to a file, an exec failure reported as a Status (not as exit code 127), and RAII ownership:
// the child is killed (SIGKILL) and reaped when its Subprocess dies, a reaped pid is never
// signalled again (pid() turns -1 at reap), and every descriptor is closed on every path.
//   util::SpawnOptions o; o.out = util::Stream::kPipe; o.err_path = "worker.err";
//   auto p = util::Subprocess::Spawn({"/bin/ls", "-l"}, o);  // StatusOr<Subprocess>
//   read(p->stdout_fd(), ...); util::ExitStatus st = p->Wait();
// Thread-safety: one Subprocess is used by one thread at a time (it is move-only). Nothing else
// in the process may reap its child (no waitpid(-1), SIGCHLD not ignored).
#pragma once
#include <sys/types.h>

#include <string>
#include <vector>

#include "absl/status/statusor.h"

namespace ilot::util {

/// A file descriptor closed on destruction (move-only).
class UniqueFd {
 public:
  UniqueFd() = default;
  explicit UniqueFd(int fd) : fd_(fd) {}
  ~UniqueFd() { Reset(); }
  UniqueFd(UniqueFd&& o) noexcept : fd_(o.Release()) {}
  UniqueFd& operator=(UniqueFd&& o) noexcept;
  UniqueFd(const UniqueFd&) = delete;
  UniqueFd& operator=(const UniqueFd&) = delete;
  [[nodiscard]] int get() const { return fd_; }
  [[nodiscard]] bool valid() const { return fd_ >= 0; }
  int Release();
  void Reset(int fd = -1);

 private:
  int fd_ = -1;
};

/// How a child's process ended (a waitpid status).
struct ExitStatus {
  int raw = 0;
  bool lost = false;  ///< the child was reaped elsewhere (waitpid failed): the status is unknown
  [[nodiscard]] bool exited() const;
  [[nodiscard]] int exit_code() const;  ///< -1 unless exited()
  [[nodiscard]] bool signaled() const;
  [[nodiscard]] int term_signal() const;  ///< 0 unless signaled()
  [[nodiscard]] bool success() const { return !lost && exited() && exit_code() == 0; }
  /// "exit 3", "signal 9", "status lost".
  [[nodiscard]] std::string ToString() const;
};

enum class Stream {
  kInherit,  ///< the parent's descriptor
  kPipe,     ///< a pipe; the parent reads stdout_fd() / stderr_fd()
  kFile,     ///< truncate-or-create the file named by out_path / err_path (mode 0644)
  kNull,     ///< /dev/null
};

struct SpawnOptions {
  Stream out = Stream::kInherit;
  std::string out_path;  ///< for Stream::kFile
  Stream err = Stream::kInherit;
  std::string err_path;  ///< for Stream::kFile
  /// The child gets SIGKILL when the *thread* that spawned it exits (PR_SET_PDEATHSIG).
  bool kill_with_parent_thread = false;
};

class Subprocess {
 public:
  /// Starts argv[0] (a path, not searched in PATH) with argv. The child starts with an empty
  /// signal mask. InvalidArgument for an empty argv; Internal for pipe/fork failures; NotFound /
  /// PermissionDenied (naming the binary) when exec fails — then nothing is left running or open.
  static absl::StatusOr<Subprocess> Spawn(const std::vector<std::string>& argv,
                                          const SpawnOptions& options = {});

  Subprocess() = default;  ///< owns no process
  ~Subprocess();           ///< kills (SIGKILL) and reaps a running child; closes the pipes
  Subprocess(Subprocess&& o) noexcept;
  Subprocess& operator=(Subprocess&& o) noexcept;
  Subprocess(const Subprocess&) = delete;
  Subprocess& operator=(const Subprocess&) = delete;

  /// The child's pid while it is not reaped, else -1.
  [[nodiscard]] pid_t pid() const { return pid_; }
  [[nodiscard]] bool reaped() const { return pid_ < 0; }
  /// The parent's end of the stdout / stderr pipe (-1 without Stream::kPipe or once closed).
  [[nodiscard]] int stdout_fd() const { return out_.get(); }
  [[nodiscard]] int stderr_fd() const { return err_.get(); }
  void CloseStdout() { out_.Reset(); }
  void CloseStderr() { err_.Reset(); }

  /// Sends `sig` to the child. Returns false (and signals nothing) once the child is reaped.
  bool Kill(int sig);
  /// Reaps the child if it has ended, without blocking. True once the child is reaped (now or
  /// before; see status()), false while it runs.
  bool TryWait();
  /// Blocks until the child ends and reaps it (returns at once if already reaped).
  ExitStatus Wait();
  /// The exit status once reaped.
  [[nodiscard]] const ExitStatus& status() const { return status_; }

 private:
  void Release();  // kill + reap + close
  pid_t pid_ = -1;
  UniqueFd out_, err_;
  ExitStatus status_;
};

/// Number of open descriptors of this process (entries of /proc/self/fd), for leak checks.
int CountOpenFds();

}  // namespace ilot::util
