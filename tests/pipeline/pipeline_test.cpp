#include "mvr/pipeline/pipeline.h"

#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <filesystem>
#include <fstream>
#include <functional>

#include "mvr/core/error.h"
#include "mvr/io/atomic_file.h"
#include "mvr/pipeline/reconstruct.h"
#include "test_support.h"

namespace mvr {
namespace {

// A stage that writes one file whose content depends on its option and its inputs, and counts
// how often it ran.
class FakeStage : public Stage {
 public:
  FakeStage(std::string name, std::vector<std::string> deps, int* runs, std::string option = "a",
            std::string needs_file = "")
      : name_(std::move(name)),
        deps_(std::move(deps)),
        runs_(runs),
        option_(std::move(option)),
        needs_file_(std::move(needs_file)) {}
  std::string Name() const override { return name_; }
  std::vector<std::string> DependsOn() const override { return deps_; }
  std::string OutputDir(const Workspace& ws) const override { return ws.Path(name_); }
  std::string OptionsKey() const override { return "option=" + option_; }
  StageDecision Needed(const Workspace& ws) const override {
    if (!needs_file_.empty() && !std::filesystem::exists(ws.Path(needs_file_))) {
      return {false, "no " + needs_file_};
    }
    return {true, ""};
  }
  void Run(const Workspace& ws, StageReport* report) override {
    ++*runs_;
    if (fail) throw Error("stage " + name_ + " failed on purpose");
    WriteStringAtomic(ws.Path(name_ + "/out.txt"), option_);
    // One more file per option value, in a sub-folder (an output that a later run may not make).
    WriteStringAtomic(ws.Path(name_ + "/by_option/" + option_ + ".txt"), "made with " + option_);
    // A result that tells runs apart (the cached run must report the one that made the outputs).
    report->result = FeaturesResult{*runs_, 0, 1000 * *runs_, 1000.0};
  }
  void set_option(std::string o) { option_ = std::move(o); }
  bool fail = false;

 private:
  std::string name_;
  std::vector<std::string> deps_;
  int* runs_;
  std::string option_;
  std::string needs_file_;
};

struct Fixture {
  int a = 0, b = 0, c = 0, hull = 0;
  Pipeline pipeline;
  FakeStage* sa;
  FakeStage* sb;
  Fixture() {
    auto A = std::make_unique<FakeStage>("features", std::vector<std::string>{}, &a);
    auto B = std::make_unique<FakeStage>("matching", std::vector<std::string>{"features"}, &b);
    auto C = std::make_unique<FakeStage>("stereo", std::vector<std::string>{}, &c);
    auto H = std::make_unique<FakeStage>("hull", std::vector<std::string>{"features"}, &hull, "x",
                                         "masks");
    sa = A.get();
    sb = B.get();
    pipeline.AddStage(std::move(A));
    pipeline.AddStage(std::move(B));
    pipeline.AddStage(std::move(C));
    pipeline.AddStage(std::move(H));
  }
};

TEST(Pipeline, SecondRunDoesNoStageWork) {
  test::TempDir dir;
  Workspace ws(dir.path());
  Fixture f;
  f.pipeline.Run(ws, {});
  EXPECT_EQ(f.a + f.b + f.c, 3);
  const auto reports = f.pipeline.Run(ws, {});
  EXPECT_EQ(f.a + f.b + f.c, 3);
  for (const StageReport& r : reports) EXPECT_NE(r.status, StageStatus::kRan) << r.name;
}

// A cached stage reports the result of the run that made its outputs (kept in its stamp); a
// result that cannot be read leaves the stage cached, without a result.
TEST(Pipeline, ACachedStageReportsTheResultOfTheRunThatMadeItsOutputs) {
  test::TempDir dir;
  Workspace ws(dir.path());
  Fixture f;
  f.pipeline.Run(ws, {});
  f.sb->set_option("b2");  // matching runs again, features is cached
  const auto reports = f.pipeline.Run(ws, {});
  ASSERT_EQ(reports[0].name, "features");
  EXPECT_EQ(reports[0].status, StageStatus::kCached);
  const auto* r = std::get_if<FeaturesResult>(&reports[0].result);
  ASSERT_NE(r, nullptr);
  EXPECT_EQ(r->images, 1);
  EXPECT_EQ(r->keypoints, 1000);
  EXPECT_EQ(reports[1].status, StageStatus::kRan);
  EXPECT_EQ(std::get<FeaturesResult>(reports[1].result).images, 2);  // the matching stage's own
  // An ill-typed result in the stamp: still cached, no result.
  const std::string stamp = ws.Path("features/stamp.json");
  std::string text = ReadFileToString(stamp);
  const std::string field = "\"keypoints\":1000";
  const size_t at = text.find(field);
  ASSERT_NE(at, std::string::npos) << text;
  text.replace(at, field.size(), "\"keypoints\":\"x\"");
  WriteStringAtomic(stamp, text);
  const auto again = f.pipeline.Run(ws, {});
  EXPECT_EQ(again[0].status, StageStatus::kCached);
  EXPECT_TRUE(std::holds_alternative<std::monostate>(again[0].result));
}

TEST(Pipeline, ChangedOptionRerunsOnlyWhatDependsOnIt) {
  test::TempDir dir;
  Workspace ws(dir.path());
  Fixture f;
  f.pipeline.Run(ws, {});
  f.sb->set_option("b2");  // matching changes: matching reruns; features and stereo do not
  f.pipeline.Run(ws, {});
  EXPECT_EQ(f.a, 1);
  EXPECT_EQ(f.b, 2);
  EXPECT_EQ(f.c, 1);
  f.sa->set_option("a2");  // features changes: features and matching rerun
  const auto plan = f.pipeline.MakePlan(ws, {});
  EXPECT_EQ(plan[0].action, StageAction::kRun);
  EXPECT_EQ(plan[0].reason, "inputs or options changed");
  EXPECT_EQ(plan[1].action, StageAction::kRun);
  EXPECT_EQ(plan[2].action, StageAction::kCached);
  f.pipeline.Run(ws, {});
  EXPECT_EQ(f.a, 2);
  EXPECT_EQ(f.b, 3);
  EXPECT_EQ(f.c, 1);
}

TEST(Pipeline, SceneWithoutMasksPlansNoHull) {
  test::TempDir dir;
  Workspace ws(dir.path());
  Fixture f;
  auto plan = f.pipeline.MakePlan(ws, {});
  EXPECT_EQ(plan[3].action, StageAction::kSkipped);
  EXPECT_EQ(plan[3].reason, "no masks");
  f.pipeline.Run(ws, {});
  EXPECT_EQ(f.hull, 0);
  std::filesystem::create_directories(ws.Path("masks"));
  plan = f.pipeline.MakePlan(ws, {});
  EXPECT_EQ(plan[3].action, StageAction::kRun);
}

TEST(Pipeline, OnlyFromAndForceOverrideThePlan) {
  test::TempDir dir;
  Workspace ws(dir.path());
  Fixture f;
  f.pipeline.Run(ws, {});
  PipelineOptions only;
  only.only = {"stereo"};
  f.pipeline.Run(ws, only);
  EXPECT_EQ(f.c, 2);
  EXPECT_EQ(f.a, 1);
  PipelineOptions from;
  from.from = "matching";
  const auto plan = f.pipeline.MakePlan(ws, from);
  EXPECT_EQ(plan[0].action, StageAction::kKept);
  EXPECT_EQ(plan[1].action, StageAction::kRun);
  EXPECT_EQ(plan[2].action, StageAction::kRun);
  PipelineOptions force;
  force.force = true;
  f.pipeline.Run(ws, force);
  EXPECT_EQ(f.a, 2);
  PipelineOptions bad;
  bad.only = {"nope"};
  EXPECT_THROW(f.pipeline.MakePlan(ws, bad), OptionError);
}

// The per-stage tools: --only with only_if_outdated runs the stage only when it is not up to
// date, so a stage that an earlier run made is reused.
TEST(Pipeline, OnlyIfOutdatedReusesAnUpToDateStage) {
  test::TempDir dir;
  Workspace ws(dir.path());
  Fixture f;
  f.pipeline.Run(ws, {});
  PipelineOptions o;
  o.only = {"matching"};
  o.only_if_outdated = true;
  std::vector<StageReport> reports = f.pipeline.Run(ws, o);
  EXPECT_EQ(f.b, 1);
  EXPECT_EQ(reports[1].status, StageStatus::kCached);
  f.sb->set_option("b2");
  reports = f.pipeline.Run(ws, o);
  EXPECT_EQ(f.b, 2);
  EXPECT_EQ(reports[1].status, StageStatus::kRan);
  EXPECT_EQ(f.a, 1);  // features was kept
}

// A kept stage's output stays as it was made: what depends on it is keyed by its stamp, not by
// the options the kept stage would have in this run.
TEST(Pipeline, StagesAfterAKeptStageAreKeyedByItsStamp) {
  test::TempDir dir;
  Workspace ws(dir.path());
  Fixture f;
  f.pipeline.Run(ws, {});
  f.sa->set_option("a2");  // features would change, but it is not run
  PipelineOptions o;
  o.only = {"matching"};
  o.only_if_outdated = true;
  const std::vector<StageReport> reports = f.pipeline.Run(ws, o);
  EXPECT_EQ(reports[0].status, StageStatus::kKept);
  EXPECT_EQ(reports[1].status, StageStatus::kCached);
  EXPECT_EQ(f.a + f.b, 2);
  // A full run then sees features out of date, and matching with it.
  const std::vector<PlannedStage> plan = f.pipeline.MakePlan(ws, {});
  EXPECT_EQ(plan[0].action, StageAction::kRun);
  EXPECT_EQ(plan[1].action, StageAction::kRun);
}

TEST(Pipeline, FailedStageStopsItsDependentsOnlyAndIsRetried) {
  test::TempDir dir;
  Workspace ws(dir.path());
  Fixture f;
  f.sa->fail = true;
  const auto reports = f.pipeline.Run(ws, {});
  EXPECT_EQ(reports[0].status, StageStatus::kFailed);
  EXPECT_NE(reports[0].reason.find("on purpose"), std::string::npos);
  EXPECT_EQ(reports[1].status, StageStatus::kSkipped);
  EXPECT_EQ(reports[2].status, StageStatus::kRan);  // independent
  EXPECT_EQ(f.b, 0);
  f.sa->fail = false;
  f.pipeline.Run(ws, {});  // resumes: features and matching run, stereo is cached
  EXPECT_EQ(f.a, 2);
  EXPECT_EQ(f.b, 1);
  EXPECT_EQ(f.c, 1);
}

TEST(Pipeline, KilledStageIsNotConsideredDone) {
  // A stage that died half-way leaves no stamp (the runner removes it before running), so the next
  // run redoes it.
  test::TempDir dir;
  Workspace ws(dir.path());
  Fixture f;
  f.pipeline.Run(ws, {});
  std::filesystem::remove(ws.Path("matching/stamp.json"));
  f.pipeline.Run(ws, {});
  EXPECT_EQ(f.b, 2);
  EXPECT_EQ(f.a, 1);
}

// Every stage reads its options when the pipeline is built, so `plan` refuses what the run would.
OptionError PlanError(const std::string& config_text,
                      const std::map<std::string, std::map<std::string, std::string>>& flags,
                      const test::TempDir& dir) {
  ReconstructOptions o;
  o.input = test::SourceDir() + "/datasets-synthetic/smoke.json";
  o.workspace = dir.File("ws");
  if (!config_text.empty()) {
    o.config_file = dir.File("c.json");
    WriteStringAtomic(o.config_file, config_text);
  }
  o.stage_options = flags;
  try {
    PlanReconstruction(o);
  } catch (const OptionError& e) {
    return e;
  }
  ADD_FAILURE() << "no OptionError for " << config_text;
  return OptionError("", "");
}

TEST(StageOptions, ConfigValuesOutOfRangeAreUsageErrorsNamingFileAndField) {
  test::TempDir dir;
  const std::string config = dir.File("c.json");
  // Wrapped to 100 in an int before.
  OptionError e = PlanError(R"({"features": {"max_features": 4294967396}})", {}, dir);
  EXPECT_EQ(e.file(), config);
  EXPECT_EQ(e.field(), "features.max_features");
  EXPECT_NE(e.message().find("[-2147483648, 2147483647], got 4294967396"), std::string::npos)
      << e.what();
  // A failed Check() of the stage names the file too.
  e = PlanError(R"({"features": {"max_orientations": 9}})", {}, dir);
  EXPECT_EQ(e.file(), config);
  EXPECT_EQ(e.field(), "features.max_orientations");
  // The hull's limit, at plan time.
  e = PlanError(R"({"hull": {"resolution": 100000}})", {}, dir);
  EXPECT_EQ(e.file(), config);
  EXPECT_EQ(e.field(), "hull.resolution");
  EXPECT_NE(e.message().find("4096"), std::string::npos) << e.what();
  // An unknown key and a wrong type are the same kind of error.
  e = PlanError(R"({"features": {"max_featurez": 1}})", {}, dir);
  EXPECT_EQ(e.file(), config);
  // The same value as a flag names the flag.
  e = PlanError("", {{"features", {{"max_features", "4294967396"}}}}, dir);
  EXPECT_EQ(e.file(), "");
  EXPECT_EQ(e.field(), "--max-features");
  // A flag overriding a good config value is blamed, not the file.
  e = PlanError(R"({"features": {"max_orientations": 2}})",
                {{"features", {{"max_orientations", "9"}}}}, dir);
  EXPECT_EQ(e.file(), "");
}

// Found by fuzzing (tests/fuzz/fuzz_config.cpp, "55e5555"): a number beyond double's range is the
// JSON library's out_of_range, not its parse_error, and ended `mvrecon` as an uncaught exception.
TEST(StageOptions, ConfigNumberBeyondDoubleIsAUsageErrorNamingTheFile) {
  test::TempDir dir;
  ReconstructOptions o;
  o.input = test::SourceDir() + "/datasets-synthetic/smoke.json";
  o.workspace = dir.File("ws");
  o.config_file = dir.File("c.json");
  WriteStringAtomic(o.config_file, R"({"features": {"max_features": 1e400}})");
  try {
    PlanReconstruction(o);
    ADD_FAILURE() << "1e400 was read";
  } catch (const OptionError& e) {  // a config that does not parse is an option error (exit 2)
    EXPECT_EQ(e.file(), o.config_file);
    EXPECT_NE(std::string(e.what()).find("number overflow"), std::string::npos) << e.what();
  }
}

std::string ReadText(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

// A finished stage's stamp records its outputs; a missing, truncated or edited one, or a stamp
// that cannot be read, makes the planner run the stage again (with the reason, as a warning),
// and nothing else.
TEST(Pipeline, DamagedOutputOfAFinishedStageIsDetectedAndRerun) {
  test::TempDir dir;
  Workspace ws(dir.path());
  Fixture f;
  f.pipeline.Run(ws, {});
  const StageStamp stamp = ReadStageStampFile(ws.Path("features"));
  ASSERT_EQ(stamp.state, StageStamp::State::kFinished);
  ASSERT_EQ(stamp.outputs.size(), 2u);  // by_option/a.txt, out.txt (not the stamp itself)
  EXPECT_EQ(stamp.outputs[0].path, "by_option/a.txt");
  EXPECT_EQ(stamp.outputs[1].path, "out.txt");
  EXPECT_EQ(stamp.outputs[1].size, 1u);
  const std::string out = ws.Path("features/out.txt");
  struct Case {
    const char* what;
    std::function<void()> damage;
    const char* reason;
  };
  const Case cases[] = {
      {"deleted", [&] { std::filesystem::remove(out); }, "features/out.txt is missing"},
      {"truncated", [&] { WriteStringAtomic(out, ""); }, "features/out.txt has 0 bytes, 1 when"},
      {"edited", [&] { WriteStringAtomic(out, "z"); }, "features/out.txt was changed after"},
      {"stamp cut short",
       [&] {
         const std::string p = ws.Path("features/stamp.json");
         WriteStringAtomic(p, ReadText(p).substr(0, 40));
       },
       "features/stamp.json is unreadable"},
  };
  int runs = 1;
  for (const Case& c : cases) {
    SCOPED_TRACE(c.what);
    c.damage();
    const std::vector<PlannedStage> plan = f.pipeline.MakePlan(ws, {});
    EXPECT_EQ(plan[0].action, StageAction::kRun);
    EXPECT_TRUE(plan[0].damaged);
    EXPECT_NE(plan[0].reason.find(c.reason), std::string::npos) << plan[0].reason;
    EXPECT_EQ(plan[2].action, StageAction::kCached);  // an independent stage is not disturbed
    const std::vector<StageReport> reports = f.pipeline.Run(ws, {});
    EXPECT_EQ(f.a, ++runs);
    EXPECT_EQ(reports[0].status, StageStatus::kRan);
    ASSERT_EQ(reports[0].warnings.size(), 1u);
    EXPECT_NE(reports[0].warnings[0].find(c.reason), std::string::npos);
    EXPECT_EQ(ReadText(out), "a");
    EXPECT_EQ(f.pipeline.MakePlan(ws, {})[0].action, StageAction::kCached);
  }
  EXPECT_EQ(f.c, 1);
}

// --from and --only keep the stages before them as they are, but not a damaged one: a deleted
// output of a kept stage would otherwise be silently missing downstream.
TEST(Pipeline, KeptStageWithADamagedOutputRunsAgain) {
  test::TempDir dir;
  Workspace ws(dir.path());
  Fixture f;
  f.pipeline.Run(ws, {});
  PipelineOptions from;
  from.from = "matching";
  EXPECT_EQ(f.pipeline.MakePlan(ws, from)[0].action, StageAction::kKept);
  std::filesystem::remove(ws.Path("features/by_option/a.txt"));
  const std::vector<PlannedStage> plan = f.pipeline.MakePlan(ws, from);
  EXPECT_EQ(plan[0].action, StageAction::kRun);
  EXPECT_NE(plan[0].reason.find("features/by_option/a.txt is missing"), std::string::npos)
      << plan[0].reason;
  f.pipeline.Run(ws, from);
  EXPECT_EQ(f.a, 2);
  EXPECT_TRUE(std::filesystem::exists(ws.Path("features/by_option/a.txt")));
}

// A stage whose output cannot be written fails, naming the path, and is not stamped done; the
// stages before it keep their outputs and stamps; once the obstacle is gone the stage runs.
TEST(Pipeline, WriteFailureFailsTheStageWithoutAStamp) {
  test::TempDir dir;
  Workspace ws(dir.path());
  Fixture f;
  f.pipeline.Run(ws, {});
  f.sb->set_option("b2");
  // A file where the stage needs a folder: unlike a read-only folder, this stops root too.
  std::filesystem::remove_all(ws.Path("matching/by_option"));
  WriteStringAtomic(ws.Path("matching/by_option"), "in the way");
  const std::vector<StageReport> reports = f.pipeline.Run(ws, {});
  EXPECT_EQ(reports[1].status, StageStatus::kFailed);
  EXPECT_NE(reports[1].reason.find(ws.Path("matching/by_option/b2.txt")), std::string::npos)
      << reports[1].reason;
  EXPECT_EQ(ReadStageStampFile(ws.Path("matching")).state, StageStamp::State::kRunning);
  EXPECT_EQ(f.pipeline.MakePlan(ws, {})[1].reason, "not finished by an earlier run");
  EXPECT_EQ(f.pipeline.MakePlan(ws, {})[0].action, StageAction::kCached);
  EXPECT_EQ(ReadText(ws.Path("features/out.txt")), "a");
  std::filesystem::remove(ws.Path("matching/by_option"));
  EXPECT_EQ(f.pipeline.Run(ws, {})[1].status, StageStatus::kRan);
  EXPECT_EQ(ReadText(ws.Path("matching/by_option/b2.txt")), "made with b2");
}

// Outputs of an earlier run that a new run does not make again are removed (they were
// mvrecon's); a file the user put into the stage's folder is never touched.
TEST(Pipeline, OnlyFilesMvreconWroteAreRemoved) {
  test::TempDir dir;
  Workspace ws(dir.path());
  Fixture f;
  f.pipeline.Run(ws, {});
  WriteStringAtomic(ws.Path("features/by_option/user.txt"), "mine");
  WriteStringAtomic(ws.Path("features/user.txt"), "mine");
  f.sa->set_option("a2");
  f.pipeline.Run(ws, {});
  EXPECT_FALSE(std::filesystem::exists(ws.Path("features/by_option/a.txt")));
  EXPECT_EQ(ReadText(ws.Path("features/by_option/a2.txt")), "made with a2");
  EXPECT_EQ(ReadText(ws.Path("features/by_option/user.txt")), "mine");
  EXPECT_EQ(ReadText(ws.Path("features/user.txt")), "mine");
  // A run killed inside the stage leaves no record of what it wrote but its start time: files
  // newer than it are its own, and go when the next run does not make them.
  const int64_t started = FileSystemNow(ws.Path("features"));
  WriteRunningStamp(ws.Path("features"), "features", started, {});
  const std::string killed = ws.Path("features/by_option/killed.txt");
  WriteStringAtomic(killed, "half-done run");
  // Written at the killed run's start, not within the file system's clock tick of the next run.
  const struct timespec when[2] = {{started / 1000000000, started % 1000000000},
                                   {started / 1000000000, started % 1000000000}};
  ASSERT_EQ(utimensat(AT_FDCWD, killed.c_str(), when, 0), 0);
  f.pipeline.Run(ws, {});
  EXPECT_FALSE(std::filesystem::exists(ws.Path("features/by_option/killed.txt")));
  EXPECT_EQ(ReadText(ws.Path("features/user.txt")), "mine");
}

// Found by fuzzing the stamp reader (tests/fuzz/fuzz_stamp.cpp checks every record; the reader
// before this fix gave it "/a.feat"): a record's path was taken as it is, so an edited stamp
// naming a file outside the stage's folder made the next run delete it as an earlier output.
TEST(Pipeline, StampRecordsOutsideTheStageFolderAreRefused) {
  test::TempDir dir;
  Workspace ws(dir.path());
  Fixture f;
  f.pipeline.Run(ws, {});
  WriteStringAtomic(ws.Path("user.txt"), "mine");
  int round = 0;
  for (const std::string& bad :
       {std::string("../user.txt"), ws.Path("user.txt"), std::string("sub/../../user.txt")}) {
    WriteRunningStamp(ws.Path("features"), "features", 0, {{"out.txt", 1, 0}, {bad, 4, 0}});
    const StageStamp stamp = ReadStageStampFile(ws.Path("features"));
    EXPECT_EQ(stamp.state, StageStamp::State::kUnreadable) << bad;
    EXPECT_TRUE(stamp.outputs.empty()) << bad;
    EXPECT_NE(stamp.problem.find("is not below the stage's folder"), std::string::npos)
        << stamp.problem;
    const int runs = f.a;
    f.sa->set_option("b" + std::to_string(round++));
    f.pipeline.Run(ws, {});
    EXPECT_EQ(f.a, runs + 1) << bad;
    EXPECT_EQ(ReadText(ws.Path("user.txt")), "mine") << bad;
  }
  // Sizes that are not byte counts (negative, fractional) make the stamp unreadable too, as
  // does a non-integer start time.
  for (
      const char* text :
      {R"({"stage": "features", "key": "ab", "outputs": [{"path": "out.txt", "size": -1, "hash": "0"}]})",
       R"({"stage": "features", "key": "ab", "outputs": [{"path": "out.txt", "size": 1.5, "hash": "0"}]})",
       R"({"stage": "features", "state": "running", "started_ns": 1e300, "outputs": []})"}) {
    WriteStringAtomic(ws.Path("features/stamp.json"), text);
    EXPECT_EQ(ReadStageStampFile(ws.Path("features")).state, StageStamp::State::kUnreadable)
        << text;
  }
}

}  // namespace
}  // namespace mvr
