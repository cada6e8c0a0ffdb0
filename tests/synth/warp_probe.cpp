#include <cstdio>
#include <string>
#include "gt_checks.h"
int main(int argc, char** argv) {
  const std::string dir = argv[1];
  for (int k = 2; k + 1 < argc; k += 2) {
    auto r = mvr::test::WarpCompare(dir, std::stoi(argv[k]), std::stoi(argv[k + 1]));
    std::printf("%s %s: covisible %zu mean %.2f within %.3f\n", argv[k], argv[k + 1], r.covisible,
                r.mean_abs_error, r.fraction_within);
  }
  auto p = mvr::test::CheckProjections(dir);
  std::printf("points %zu obs %zu max err %.2e track %.2f\n", p.num_points, p.num_observations,
              p.max_error_px, p.mean_track_length);
  double a;
  double r = mvr::test::MaxUnprojectionDistance(dir, {0, 1}, 50, 3, &a);
  std::printf("unproject rel %.2e abs %.2e\n", r, a);
}
