#include "mvr/pipeline/workspace.h"

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "mvr/io/atomic_file.h"
#include "test_support.h"

namespace mvr {
namespace {

namespace fs = std::filesystem;

std::string HostName() {
  char host[256] = {};
  gethostname(host, sizeof(host) - 1);
  return host;
}

// The pid of a process that has exited (and been reaped): no process has it for now.
pid_t DeadPid() {
  const pid_t child = fork();
  if (child == 0) _exit(0);
  int status = 0;
  waitpid(child, &status, 0);
  return child;
}

TEST(WorkspaceLock, ASecondHolderIsToldWhoHoldsIt) {
  test::TempDir dir;
  {
    const WorkspaceLock first(dir.path());
    EXPECT_TRUE(first.taken_over().empty());
    try {
      const WorkspaceLock second(dir.path());
      ADD_FAILURE() << "a second lock was granted";
    } catch (const WorkspaceBusyError& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find("pid " + std::to_string(getpid())), std::string::npos) << what;
      EXPECT_NE(what.find("on host " + HostName()), std::string::npos) << what;
      EXPECT_NE(what.find("since 20"), std::string::npos) << what;
    }
  }
  // Released: the file is gone and the next run gets the lock without a word.
  EXPECT_FALSE(fs::exists(dir.File(".mvrecon.lock")));
  const WorkspaceLock again(dir.path());
  EXPECT_TRUE(again.taken_over().empty());
}

TEST(WorkspaceLock, StaleLockOfADeadProcessIsTakenOver) {
  test::TempDir dir;
  const pid_t dead = DeadPid();
  WriteStringAtomic(dir.File(".mvrecon.lock"), "{\"pid\": " + std::to_string(dead) +
                                                   ", \"host\": \"" + HostName() +
                                                   "\", \"since\": \"2026-12-20T20:00:00Z\"}\n");
  const WorkspaceLock lock(dir.path());
  EXPECT_EQ(lock.taken_over(), "pid " + std::to_string(dead) + " on host " + HostName() +
                                   " since 2026-12-20T20:00:00Z");
  // Now held by this process: another claim is refused.
  EXPECT_THROW(WorkspaceLock second(dir.path()), WorkspaceBusyError);
}

TEST(ClaimWorkspace, RefusesUserFoldersAndPlacesThatAreNeverWorkspaces) {
  test::TempDir dir;
  EXPECT_THROW(ClaimWorkspace("/", false), OptionError);
  EXPECT_THROW(ClaimWorkspace("/", true), OptionError);  // not even with --force
  EXPECT_THROW(ClaimWorkspace("/usr", true), OptionError);
  {
    const char* old_home = std::getenv("HOME");
    const std::string saved = old_home ? old_home : "";
    setenv("HOME", dir.path().c_str(), 1);
    EXPECT_THROW(ClaimWorkspace(dir.path() + "/", true), OptionError);
    if (old_home) setenv("HOME", saved.c_str(), 1);
  }
  // New and empty folders become workspaces (with the marker); the lock is held meanwhile.
  {
    const auto lock = ClaimWorkspace(dir.File("new/ws"), false);
    EXPECT_TRUE(fs::exists(dir.File("new/ws/.mvrecon")));
    EXPECT_THROW(ClaimWorkspace(dir.File("new/ws"), false), WorkspaceBusyError);
  }
  EXPECT_NO_THROW(ClaimWorkspace(dir.File("new/ws"), false));  // marked: it is a workspace
  // A user's folder: refused, nothing left behind, unless --force; its files stay.
  const std::string user = dir.File("user");
  WriteStringAtomic(user + "/features/notes.txt", "mine");
  try {
    ClaimWorkspace(user, false);
    ADD_FAILURE() << "a user's folder was taken";
  } catch (const OptionError& e) {
    EXPECT_NE(std::string(e.what()).find("did not make"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(fs::exists(user + "/.mvrecon"));
  EXPECT_FALSE(fs::exists(user + "/.mvrecon.lock"));
  EXPECT_NO_THROW(ClaimWorkspace(user, true));
  EXPECT_TRUE(fs::exists(user + "/.mvrecon"));
  EXPECT_TRUE(fs::exists(user + "/features/notes.txt"));
  // A workspace of an older mvrecon (no marker yet) is recognised by its files.
  WriteStringAtomic(dir.File("older/input.json"), "{}");
  EXPECT_NO_THROW(ClaimWorkspace(dir.File("older"), false));
  // A file is not a folder.
  WriteStringAtomic(dir.File("file"), "x");
  EXPECT_THROW(ClaimWorkspace(dir.File("file"), true), OptionError);
}

}  // namespace
}  // namespace mvr
