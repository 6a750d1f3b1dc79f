// core/io/atomic_write.h: a write either replaces the file whole or fails naming it, and leaves
// the earlier file and no temporary behind. The full disk is a child process with RLIMIT_FSIZE
// below the text's size and SIGXFSZ ignored, so write() fails with EFBIG part-way, as on ENOSPC.
#include "core/io/atomic_write.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace fs = std::filesystem;
using ::testing::HasSubstr;

namespace backhoe {
namespace {

std::string read_file(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream os;
  os << in.rdbuf();
  return os.str();
}

std::vector<std::string> names_in(const fs::path& dir) {
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(dir)) names.push_back(e.path().filename().string());
  return names;
}

class AtomicWrite : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("backhoe_atomic_write_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

TEST_F(AtomicWrite, WritesAndReplacesTheWholeFile) {
  const fs::path file = dir_ / "a.txt";
  write_atomically(file, "first\n");
  EXPECT_EQ(read_file(file), "first\n");
  const std::string binary("a\0b\r\nc", 6);  // binary: no newline translation, NUL kept
  write_atomically(file, binary);
  EXPECT_EQ(read_file(file), binary);
  write_atomically(file, "");
  EXPECT_EQ(read_file(file), "");
  EXPECT_THAT(names_in(dir_), ::testing::ElementsAre("a.txt"));
}

TEST_F(AtomicWrite, AFolderThatDoesNotExistIsAnErrorNamingTheFile) {
  const fs::path file = dir_ / "missing" / "a.txt";
  try {
    write_atomically(file, "text");
    FAIL() << "no error";
  } catch (const std::runtime_error& e) {
    EXPECT_THAT(e.what(), HasSubstr(file.string()));
    EXPECT_THAT(e.what(), HasSubstr("No such file or directory"));
  }
  EXPECT_THAT(names_in(dir_), ::testing::IsEmpty());
}

TEST_F(AtomicWrite, AFolderInTheWayOfTheTargetKeepsItAndLeavesNoTemporary) {
  const fs::path file = dir_ / "result.json";
  fs::create_directories(file / "inside");
  try {
    write_atomically(file, "{}\n");
    FAIL() << "no error";
  } catch (const std::runtime_error& e) {
    EXPECT_THAT(e.what(), HasSubstr("cannot move"));
    EXPECT_THAT(e.what(), HasSubstr(file.string()));
  }
  EXPECT_TRUE(fs::is_directory(file / "inside"));
  EXPECT_THAT(names_in(dir_), ::testing::ElementsAre("result.json"));
}

// Runs write_atomically(file, text) in a child whose files may grow to `limit` bytes; returns
// the child's exit code (0 written, 2 the expected error, 3 another exception) and what it said.
std::pair<int, std::string> write_in_child(const fs::path& file, const std::string& text,
                                           rlim_t limit) {
  int fds[2];
  if (pipe(fds) != 0) return {-1, "pipe failed"};
  const pid_t pid = fork();
  if (pid == 0) {
    close(fds[0]);
    signal(SIGXFSZ, SIG_IGN);
    const rlimit r{limit, limit};
    setrlimit(RLIMIT_FSIZE, &r);
    int code = 0;
    std::string message;
    try {
      write_atomically(file, text);
    } catch (const std::runtime_error& e) {
      code = 2;
      message = e.what();
    } catch (...) {
      code = 3;
    }
    if (!message.empty() && write(fds[1], message.data(), message.size()) < 0) code = 4;
    close(fds[1]);
    _exit(code);
  }
  close(fds[1]);
  std::string said;
  char buffer[512];
  ssize_t n = 0;
  while ((n = read(fds[0], buffer, sizeof buffer)) > 0) said.append(buffer, n);
  close(fds[0]);
  int status = 0;
  waitpid(pid, &status, 0);
  return {WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status), said};
}

TEST_F(AtomicWrite, AFullDiskFailsNamingTheFileAndKeepsTheEarlierOne) {
  const fs::path file = dir_ / "trajectory.csv";
  write_atomically(file, "earlier\n");
  const std::string text(64 * 1024, 'x');
  // In the first buffer's write, and in the last bytes, which reach the file only at the flush.
  for (const rlim_t limit : {rlim_t{1024}, static_cast<rlim_t>(text.size() - 100)}) {
    SCOPED_TRACE("limit " + std::to_string(limit));
    const auto [code, message] = write_in_child(file, text, limit);
    EXPECT_EQ(code, 2) << message;
    EXPECT_THAT(message, HasSubstr(file.string()));
    EXPECT_THAT(message, HasSubstr("File too large"));
    EXPECT_EQ(read_file(file), "earlier\n");
    EXPECT_THAT(names_in(dir_), ::testing::ElementsAre("trajectory.csv"));
  }
  const auto [code, message] = write_in_child(file, text, text.size() + 1);
  EXPECT_EQ(code, 0) << message;
  EXPECT_EQ(read_file(file), text);
}

}  // namespace
}  // namespace backhoe
