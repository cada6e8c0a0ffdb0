// What a process knows of the MPI job it was started in from the launcher's environment alone
// (a build without MPI refuses to run as N copies of itself on the strength of it).
#include <gtest/gtest.h>

#include <cstdlib>

#include "mvr/dist/communicator.h"

namespace mvr {
namespace {

constexpr const char* kVariables[] = {
    "OMPI_COMM_WORLD_SIZE", "OMPI_COMM_WORLD_RANK", "PMI_SIZE", "PMI_RANK", "PMIX_RANK",
    "SLURM_STEP_NUM_TASKS", "SLURM_PROCID"};

class Launcher : public ::testing::Test {
 protected:
  void SetUp() override {
    for (const char* v : kVariables) unsetenv(v);
  }
  void TearDown() override { SetUp(); }
};

TEST_F(Launcher, NoLauncherIsOneProcessOfRankZero) {
  EXPECT_FALSE(LaunchedByMpiLauncher());
  EXPECT_EQ(LauncherWorldSize(), 1);
  EXPECT_EQ(LauncherRank(), 0);
}

TEST_F(Launcher, OpenMpiAndSlurmSayHowManyAndWhich) {
  setenv("OMPI_COMM_WORLD_SIZE", "4", 1);
  setenv("OMPI_COMM_WORLD_RANK", "3", 1);
  EXPECT_TRUE(LaunchedByMpiLauncher());
  EXPECT_EQ(LauncherWorldSize(), 4);
  EXPECT_EQ(LauncherRank(), 3);
  SetUp();
  setenv("SLURM_STEP_NUM_TASKS", "16", 1);
  setenv("SLURM_PROCID", "5", 1);
  EXPECT_EQ(LauncherWorldSize(), 16);
  EXPECT_EQ(LauncherRank(), 5);
}

TEST_F(Launcher, AValueThatIsNotACountIsIgnored) {
  setenv("OMPI_COMM_WORLD_SIZE", "four", 1);
  setenv("PMI_SIZE", "2", 1);
  setenv("OMPI_COMM_WORLD_RANK", "-1", 1);
  EXPECT_EQ(LauncherWorldSize(), 2);
  EXPECT_EQ(LauncherRank(), 0);
}

}  // namespace
}  // namespace mvr
