#include "ilot/util/subprocess.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <utility>

#include "absl/strings/str_cat.h"

namespace ilot::util {

UniqueFd& UniqueFd::operator=(UniqueFd&& o) noexcept {
  if (this != &o) Reset(o.Release());
  return *this;
}

int UniqueFd::Release() { return std::exchange(fd_, -1); }

void UniqueFd::Reset(int fd) {
  if (fd_ >= 0) ::close(fd_);
  fd_ = fd;
}

bool ExitStatus::exited() const { return !lost && WIFEXITED(raw); }
int ExitStatus::exit_code() const { return exited() ? WEXITSTATUS(raw) : -1; }
bool ExitStatus::signaled() const { return !lost && WIFSIGNALED(raw); }
int ExitStatus::term_signal() const { return signaled() ? WTERMSIG(raw) : 0; }
std::string ExitStatus::ToString() const {
  if (lost) return "status lost";
  if (signaled()) return absl::StrCat("signal ", term_signal());
  return absl::StrCat("exit ", exit_code());
}

namespace {

// The child's side of one standard stream: the descriptor to dup2 onto `target` (or -1 to
// inherit), prepared before fork so the child only calls async-signal-safe functions.
struct ChildStream {
  Stream mode = Stream::kInherit;
  const char* path = nullptr;
  int pipe_write = -1;
};

absl::Status MakePipe(UniqueFd& read_end, UniqueFd& write_end) {
  int fds[2];
  if (::pipe2(fds, O_CLOEXEC) != 0) {
    return absl::InternalError(absl::StrCat("pipe: ", std::strerror(errno)));
  }
  read_end.Reset(fds[0]);
  write_end.Reset(fds[1]);
  return absl::OkStatus();
}

// In the child: points `target` at the stream; false (errno set) on failure.
bool Redirect(const ChildStream& s, int target) {
  int fd = -1;
  switch (s.mode) {
    case Stream::kInherit:
      return true;
    case Stream::kPipe:
      return ::dup2(s.pipe_write, target) >= 0;
    case Stream::kFile:
      fd = ::open(s.path, O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
      break;
    case Stream::kNull:
      fd = ::open("/dev/null", O_WRONLY | O_CLOEXEC);
      break;
  }
  if (fd < 0) return false;
  const bool ok = ::dup2(fd, target) >= 0;  // dup2 clears O_CLOEXEC on `target`
  ::close(fd);
  return ok;
}

// In the child: reports errno on the exec-error pipe and exits.
[[noreturn]] void ChildFail(int error_pipe, int stage) {
  const int report[2] = {stage, errno};
  ssize_t ignored = ::write(error_pipe, report, sizeof report);
  (void)ignored;
  ::_exit(127);
}

}  // namespace

absl::StatusOr<Subprocess> Subprocess::Spawn(const std::vector<std::string>& argv,
                                             const SpawnOptions& options) {
  if (argv.empty() || argv[0].empty()) return absl::InvalidArgumentError("spawn: empty argv");
  for (const auto& [mode, path, name] : {std::tuple{options.out, &options.out_path, "out_path"},
                                         std::tuple{options.err, &options.err_path, "err_path"}}) {
    if (mode == Stream::kFile && path->empty()) {
      return absl::InvalidArgumentError(absl::StrCat("spawn: Stream::kFile needs ", name));
    }
  }
  Subprocess p;
  UniqueFd out_write, err_write, error_read, error_write;
  if (options.out == Stream::kPipe) {
    if (auto st = MakePipe(p.out_, out_write); !st.ok()) return st;
  }
  if (options.err == Stream::kPipe) {
    if (auto st = MakePipe(p.err_, err_write); !st.ok()) return st;
  }
  if (auto st = MakePipe(error_read, error_write); !st.ok()) return st;
  const ChildStream out{options.out, options.out_path.c_str(), out_write.get()};
  const ChildStream err{options.err, options.err_path.c_str(), err_write.get()};
  std::vector<char*> args;
  args.reserve(argv.size() + 1);
  for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  const pid_t parent = ::getpid();

  const pid_t pid = ::fork();
  if (pid < 0) return absl::InternalError(absl::StrCat("fork: ", std::strerror(errno)));
  if (pid == 0) {
    // Child: async-signal-safe calls only.
    if (options.kill_with_parent_thread) {
      if (::prctl(PR_SET_PDEATHSIG, SIGKILL) != 0) ChildFail(error_write.get(), 0);
      if (::getppid() != parent) ::_exit(127);  // the parent died before prctl
    }
    if (!Redirect(out, STDOUT_FILENO)) ChildFail(error_write.get(), 1);
    if (!Redirect(err, STDERR_FILENO)) ChildFail(error_write.get(), 2);
    sigset_t none;
    sigemptyset(&none);
    ::pthread_sigmask(SIG_SETMASK, &none, nullptr);
    ::execv(args[0], args.data());
    ChildFail(error_write.get(), 3);
  }
  p.pid_ = pid;
  out_write.Reset();
  err_write.Reset();
  error_write.Reset();
  // The exec-error pipe closes (read returns 0) when exec succeeds; a report means it failed.
  int report[2] = {0, 0};
  ssize_t n;
  do {
    n = ::read(error_read.get(), report, sizeof report);
  } while (n < 0 && errno == EINTR);
  if (n == static_cast<ssize_t>(sizeof report)) {
    p.Wait();
    static constexpr const char* kStage[] = {"prctl", "redirect stdout", "redirect stderr", "exec"};
    const std::string what = report[0] == 1   ? absl::StrCat(" (", options.out_path, ")")
                             : report[0] == 2 ? absl::StrCat(" (", options.err_path, ")")
                                              : "";
    const std::string msg = absl::StrCat("spawn ", argv[0], ": ", kStage[report[0] & 3], what, ": ",
                                         std::strerror(report[1]));
    if (report[1] == ENOENT) return absl::NotFoundError(msg);
    if (report[1] == EACCES) return absl::PermissionDeniedError(msg);
    return absl::InternalError(msg);
  }
  return p;
}

Subprocess::~Subprocess() { Release(); }

Subprocess::Subprocess(Subprocess&& o) noexcept
    : pid_(std::exchange(o.pid_, -1)),
      out_(std::move(o.out_)),
      err_(std::move(o.err_)),
      status_(o.status_) {}

Subprocess& Subprocess::operator=(Subprocess&& o) noexcept {
  if (this != &o) {
    Release();
    pid_ = std::exchange(o.pid_, -1);
    out_ = std::move(o.out_);
    err_ = std::move(o.err_);
    status_ = o.status_;
  }
  return *this;
}

void Subprocess::Release() {
  out_.Reset();
  err_.Reset();
  if (pid_ > 0) {
    Kill(SIGKILL);
    Wait();
  }
}

bool Subprocess::Kill(int sig) {
  if (pid_ <= 0) return false;
  return ::kill(pid_, sig) == 0;  // not reaped: the pid is ours (a zombie at worst)
}

bool Subprocess::TryWait() {
  if (pid_ <= 0) return true;
  int raw = 0;
  pid_t r;
  do {
    r = ::waitpid(pid_, &raw, WNOHANG);
  } while (r < 0 && errno == EINTR);
  if (r == 0) return false;
  status_ = ExitStatus{raw, r != pid_};
  pid_ = -1;
  return true;
}

ExitStatus Subprocess::Wait() {
  if (pid_ <= 0) return status_;
  int raw = 0;
  pid_t r;
  do {
    r = ::waitpid(pid_, &raw, 0);
  } while (r < 0 && errno == EINTR);
  status_ = ExitStatus{raw, r != pid_};
  pid_ = -1;
  return status_;
}

int CountOpenFds() {
  std::error_code ec;
  int n = 0;
  for (auto it = std::filesystem::directory_iterator("/proc/self/fd", ec);
       !ec && it != std::filesystem::directory_iterator(); it.increment(ec)) {
    ++n;
  }
  return n - 1;  // the iterator's own descriptor
}

}  // namespace ilot::util
