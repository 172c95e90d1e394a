#include "ilot/util/subprocess.h"

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace ilot::util {
namespace {

std::string ReadAll(int fd) {
  std::string out;
  char buf[256];
  ssize_t n;
  while ((n = ::read(fd, buf, sizeof buf)) > 0) out.append(buf, static_cast<size_t>(n));
  return out;
}

// True when this process has no child at all, running or zombie.
bool NoChildren() {
  int raw = 0;
  return ::waitpid(-1, &raw, WNOHANG) < 0 && errno == ECHILD;
}

TEST(Subprocess, PipesStdoutAndReportsTheExitCode) {
  SpawnOptions o;
  o.out = Stream::kPipe;
  auto dut = Subprocess::Spawn({"/bin/sh", "-c", "echo hello; exit 3"}, o);
  ASSERT_TRUE(dut.ok()) << dut.status();
  EXPECT_GT(dut->pid(), 0);
  EXPECT_EQ(ReadAll(dut->stdout_fd()), "hello\n");
  const ExitStatus st = dut->Wait();
  EXPECT_TRUE(st.exited());
  EXPECT_EQ(st.exit_code(), 3);
  EXPECT_FALSE(st.success());
  EXPECT_EQ(st.ToString(), "exit 3");
  EXPECT_TRUE(dut->reaped());
  EXPECT_EQ(dut->pid(), -1);
}

TEST(Subprocess, StderrToAFile) {
  const auto path = std::filesystem::temp_directory_path() /
                    ("ilot_subprocess_" + std::to_string(::getpid()) + ".err");
  SpawnOptions o;
  o.err = Stream::kFile;
  o.err_path = path.string();
  o.out = Stream::kNull;
  auto dut = Subprocess::Spawn({"/bin/sh", "-c", "echo out; echo oops >&2"}, o);
  ASSERT_TRUE(dut.ok()) << dut.status();
  EXPECT_TRUE(dut->Wait().success());
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  EXPECT_EQ(ss.str(), "oops\n");
  std::filesystem::remove(path);
}

TEST(Subprocess, ExecFailureIsAStatusAndLeavesNothingBehind) {
  const int fds = CountOpenFds();
  SpawnOptions o;
  o.out = Stream::kPipe;
  o.err = Stream::kPipe;
  auto dut = Subprocess::Spawn({"/nonexistent/ilot-worker", "--x"}, o);
  ASSERT_FALSE(dut.ok());
  EXPECT_EQ(dut.status().code(), absl::StatusCode::kNotFound);
  EXPECT_NE(dut.status().message().find("/nonexistent/ilot-worker"), std::string::npos)
      << dut.status();
  EXPECT_EQ(CountOpenFds(), fds);
  EXPECT_TRUE(NoChildren());
}

TEST(Subprocess, UnopenableStderrFileIsAStatus) {
  SpawnOptions o;
  o.err = Stream::kFile;
  o.err_path = "/nonexistent-dir/x.err";
  auto dut = Subprocess::Spawn({"/bin/true"}, o);
  ASSERT_FALSE(dut.ok());
  EXPECT_NE(dut.status().message().find("/nonexistent-dir/x.err"), std::string::npos)
      << dut.status();
  EXPECT_TRUE(NoChildren());
}

TEST(Subprocess, RejectsEmptyArgvAndFileWithoutPath) {
  EXPECT_EQ(Subprocess::Spawn({}).status().code(), absl::StatusCode::kInvalidArgument);
  SpawnOptions o;
  o.out = Stream::kFile;
  EXPECT_EQ(Subprocess::Spawn({"/bin/true"}, o).status().code(),
            absl::StatusCode::kInvalidArgument);
}

TEST(Subprocess, KillThenWaitReportsTheSignalAndAReapedChildIsNeverSignalled) {
  auto dut = Subprocess::Spawn({"/bin/sleep", "60"});
  ASSERT_TRUE(dut.ok()) << dut.status();
  EXPECT_FALSE(dut->TryWait());  // still running
  EXPECT_TRUE(dut->Kill(SIGTERM));
  const ExitStatus st = dut->Wait();
  EXPECT_TRUE(st.signaled());
  EXPECT_EQ(st.term_signal(), SIGTERM);
  EXPECT_EQ(st.ToString(), "signal 15");
  // Reaped: the pid may belong to someone else now, so nothing is sent.
  EXPECT_FALSE(dut->Kill(SIGKILL));
  EXPECT_TRUE(dut->TryWait());
  EXPECT_EQ(dut->Wait().term_signal(), SIGTERM);  // the kept status
  EXPECT_TRUE(NoChildren());
}

TEST(Subprocess, TheChildStartsWithAnEmptySignalMask) {
  sigset_t term, old;
  sigemptyset(&term);
  sigaddset(&term, SIGTERM);
  ASSERT_EQ(::pthread_sigmask(SIG_BLOCK, &term, &old), 0);  // as every service's main does
  auto dut = Subprocess::Spawn({"/bin/sleep", "60"});
  ::pthread_sigmask(SIG_SETMASK, &old, nullptr);
  ASSERT_TRUE(dut.ok()) << dut.status();
  ASSERT_TRUE(dut->Kill(SIGTERM));
  EXPECT_EQ(dut->Wait().term_signal(), SIGTERM);
}

TEST(Subprocess, DestructionKillsAndReapsARunningChildAndClosesItsPipes) {
  const int fds = CountOpenFds();
  {
    SpawnOptions o;
    o.out = Stream::kPipe;
    o.err = Stream::kPipe;
    auto dut = Subprocess::Spawn({"/bin/sleep", "60"}, o);
    ASSERT_TRUE(dut.ok()) << dut.status();
    EXPECT_EQ(CountOpenFds(), fds + 2);
    Subprocess moved = std::move(*dut);  // ownership moves, the moved-from owns nothing
    EXPECT_EQ(dut->pid(), -1);
    EXPECT_FALSE(dut->Kill(SIGKILL));
    EXPECT_GT(moved.pid(), 0);
  }
  EXPECT_EQ(CountOpenFds(), fds);
  EXPECT_TRUE(NoChildren());
}

TEST(UniqueFd, ClosesOnResetAndDestruction) {
  const int fds = CountOpenFds();
  int p[2];
  ASSERT_EQ(::pipe(p), 0);
  {
    UniqueFd a(p[0]);
    UniqueFd b(p[1]);
    EXPECT_EQ(CountOpenFds(), fds + 2);
    a.Reset();
    EXPECT_FALSE(a.valid());
    EXPECT_EQ(CountOpenFds(), fds + 1);
    UniqueFd c = std::move(b);
    EXPECT_FALSE(b.valid());
    EXPECT_TRUE(c.valid());
  }
  EXPECT_EQ(CountOpenFds(), fds);
}

}  // namespace
}  // namespace ilot::util
