// The stress sweep (mvrecon stress --quick): no output ever holds a NaN, and the easy cells
// (noise up to 1 px, outliers up to 50%, moderate focal lengths, any coordinate scale) succeed.
#include <gtest/gtest.h>

#include "mvr/pipeline/stress.h"

namespace mvr {
namespace {

TEST(Stress, QuickSweepHasNoNaNAndTheEasyCellsSucceed) {
  StressOptions o;
  o.quick = true;
  o.trials = 4;
  o.seed = 3;
  const StressReport r = RunStress(o);
  std::printf("%s", FormatStressReport(r).c_str());
  EXPECT_EQ(r.total_non_finite, 0);
  int easy = 0;
  for (const StressCell& c : r.cells) {
    if (!c.easy) continue;
    ++easy;
    EXPECT_GE(c.successes, c.trials - 1) << c.sweep << ": " << c.name;
  }
  EXPECT_GE(easy, 6);
  // Every two-view cell classifies sensibly most of the time, hard ones included.
  for (const StressCell& c : r.cells) {
    if (c.sweep == "two-view") {
      EXPECT_GE(2 * c.sensible, c.trials) << c.name;
    }
  }
}

}  // namespace
}  // namespace mvr
