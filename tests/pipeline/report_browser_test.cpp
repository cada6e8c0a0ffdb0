// report.html in a real browser: the smoke scene reconstructed (two stereo pairs), its report
// opened in headless Chromium with SwiftShader's software WebGL, the page's markers read from the
// DOM and the screenshot's 3-D canvas checked for the model. Skipped without Debian's chromium or
// libjs-three; the fallback without three.js is checked by pointing MVR_THREEJS_DIR elsewhere.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <regex>

#include <nlohmann/json.hpp>

#include "mvr/io/atomic_file.h"
#include "mvr/io/bitmap_io.h"
#include "mvr/io/colmap_model.h"
#include "test_support.h"

namespace fs = std::filesystem;

namespace mvr {
namespace {

constexpr int kWindowWidth = 1200, kWindowHeight = 1700;

std::string FindChromium() {
  for (const char* p : {"/usr/bin/chromium", "/usr/bin/chromium-browser"}) {
    if (fs::exists(p)) return p;
  }
  return "";
}

// Runs headless Chromium on `html` with a profile of its own under `dir`; `mode` is
// "--dump-dom" or "--screenshot=PATH". Returns its exit code, stdout in *out.
int RunChromium(const std::string& chromium, const test::TempDir& dir, const std::string& html,
                const std::string& mode, std::string* out) {
  const std::string cmd =
      "timeout 120 " + chromium +
      " --headless --no-sandbox --disable-gpu --use-gl=angle --use-angle=swiftshader"
      " --enable-unsafe-swiftshader --no-first-run --disable-extensions --user-data-dir=" +
      dir.File("chromium-profile") + " --window-size=" + std::to_string(kWindowWidth) + "," +
      std::to_string(kWindowHeight) + " --virtual-time-budget=8000 " + mode + " file://" +
      fs::absolute(html).string() + " 2>/dev/null";
  return test::RunCommand(cmd, out);
}

// The attributes of the <html> element of a dumped DOM.
std::map<std::string, std::string> HtmlAttributes(const std::string& dom) {
  std::map<std::string, std::string> out;
  const size_t at = dom.find("<html");
  if (at == std::string::npos) return out;
  const std::string tag = dom.substr(at, dom.find('>', at) - at);
  static const std::regex kAttribute("([a-z0-9-]+)=\"([^\"]*)\"");
  for (std::sregex_iterator it(tag.begin(), tag.end(), kAttribute), end; it != end; ++it) {
    out[(*it)[1]] = (*it)[2];
  }
  return out;
}

// Pixels of the canvas rectangle "x,y,w,h" of the screenshot: the share that differs from its
// most common colour (the background, or all of a blank canvas), and how many distinct colours
// (quantised to 4 bits a channel) it has.
void CanvasContent(const std::string& png, const std::string& rect, double* foreground_share,
                   size_t* colours) {
  const BitmapU8 shot = ReadBitmap(png, 3);
  int x0 = 0, y0 = 0, w = 0, h = 0;
  ASSERT_EQ(std::sscanf(rect.c_str(), "%d,%d,%d,%d", &x0, &y0, &w, &h), 4) << rect;
  ASSERT_GT(w, 100);
  ASSERT_GT(h, 100);
  ASSERT_LE(x0 + w, shot.width) << "the canvas is outside the screenshot";
  ASSERT_LE(y0 + h, shot.height) << "the canvas is outside the screenshot";
  std::map<int, size_t> histogram;
  for (int y = y0; y < y0 + h; ++y) {
    for (int x = x0; x < x0 + w; ++x) {
      ++histogram[(shot(x, y, 0) >> 4) << 8 | (shot(x, y, 1) >> 4) << 4 | (shot(x, y, 2) >> 4)];
    }
  }
  size_t mode = 0;
  for (const auto& [colour, n] : histogram) mode = std::max(mode, n);
  const double pixels = static_cast<double>(w) * h;
  *foreground_share = (pixels - static_cast<double>(mode)) / pixels;
  *colours = histogram.size();
}

TEST(ReportBrowser, ThreeDViewRendersTheModel) {
  const std::string chromium = FindChromium();
  if (chromium.empty()) GTEST_SKIP() << "chromium is not installed (scripts/setup.sh)";
  if (!fs::exists(std::string(MVR_THREEJS_DIR) + "/three.min.js")) {
    GTEST_SKIP() << "libjs-three is not installed (scripts/setup.sh)";
  }
  test::TempDir dir;
  const std::string ws = dir.File("ws");
  const std::string config = dir.File("c.json");
  // Two stereo pairs (a fused cloud in well under a second) and a coarse hull: a short run that
  // has every layer of the view.
  std::ofstream(config) << R"({"stereo": {"pairs": "model", "max_pairs": 2},
                               "hull": {"resolution": 64}})";
  const std::string reconstruct = test::MvreconBinary() + " -q reconstruct smoke --out " + ws +
                                  " --config " + config + " --threads 2 2>&1";
  std::string out;
  ASSERT_EQ(test::RunCommand(reconstruct, &out), 0) << out;
  const std::string html = ws + "/report.html";
  const std::string page = ReadFileToString(html);
  EXPECT_EQ(page.find("src=\"http"), std::string::npos) << "the page loads nothing from the net";
  EXPECT_NE(page.find("id=\"mvr-view3d-data\""), std::string::npos);
  EXPECT_NE(page.find("<table class=\"mvr-images\">"), std::string::npos);
  EXPECT_NE(page.find("Reprojection error of the "), std::string::npos);
  EXPECT_NE(page.find("Track length of the "), std::string::npos);
  EXPECT_NE(page.find("Time of the stages that ran"), std::string::npos);

  // The DOM after the scripts ran: the view drew the sparse model and nothing logged an error.
  std::string dom;
  ASSERT_EQ(RunChromium(chromium, dir, html, "--dump-dom", &dom), 0);
  std::map<std::string, std::string> marks = HtmlAttributes(dom);
  EXPECT_EQ(marks["data-mvr-view3d"], "rendered") << dom.substr(0, 400);
  EXPECT_EQ(marks.count("data-mvr-js-errors"), 0u) << marks["data-mvr-js-errors"];
  const Reconstruction model = ReadColmapText(ws + "/sparse/0");
  EXPECT_GT(model.NumPoints3D(), 100u);
  // Every sparse point and every fused one (fewer than the view's limit) drawn.
  const nlohmann::json report = nlohmann::json::parse(ReadFileToString(ws + "/report.json"));
  size_t fused = 0;
  for (const auto& stage : report.at("stages")) {
    if (stage.at("name") == "stereo") fused = stage.at("counts").at("fused_points").get<size_t>();
  }
  EXPECT_GT(fused, 1000u);
  ASSERT_LT(fused, 100000u);
  EXPECT_EQ(marks["data-mvr-view3d-points"], std::to_string(model.NumPoints3D() + fused));
  const std::string rect = marks["data-mvr-view3d-rect"];
  ASSERT_FALSE(rect.empty());

  // The screenshot: the canvas shows the model, not an empty background.
  const std::string shot = dir.File("report.png");
  ASSERT_EQ(RunChromium(chromium, dir, html, "--screenshot=" + shot, &out), 0);
  double foreground = 0;
  size_t colours = 0;
  CanvasContent(shot, rect, &foreground, &colours);
  EXPECT_GT(foreground, 0.02) << shot;
  EXPECT_GT(colours, 200u) << shot;
  // For a look by eye: MVR_KEEP_SCREENSHOT=FILE keeps a copy of the screenshot.
  if (const char* keep = std::getenv("MVR_KEEP_SCREENSHOT"))
    fs::copy_file(shot, keep, fs::copy_options::overwrite_existing);

  // The same page with its data broken: the checks above see it.
  std::string broken_page = page;
  const size_t pos = broken_page.find("\"pos\":\"");
  ASSERT_NE(pos, std::string::npos);
  broken_page.insert(pos + 7, "!");
  const std::string broken = dir.File("broken.html");
  WriteStringAtomic(broken, broken_page);
  ASSERT_EQ(RunChromium(chromium, dir, broken, "--dump-dom", &dom), 0);
  marks = HtmlAttributes(dom);
  EXPECT_EQ(marks["data-mvr-view3d"], "failed");
  EXPECT_EQ(marks.count("data-mvr-js-errors"), 1u);
  // ... and so does the pixel check: the canvas stays empty where the model was.
  const std::string broken_shot = dir.File("broken.png");
  ASSERT_EQ(RunChromium(chromium, dir, broken, "--screenshot=" + broken_shot, &out), 0);
  CanvasContent(broken_shot, rect, &foreground, &colours);
  EXPECT_LT(foreground, 0.002) << broken_shot;
  EXPECT_LT(colours, 20u) << broken_shot;

  // Without three.js (the run is cached, the report rewritten): the note, the static pictures,
  // and a page without script errors.
  ASSERT_EQ(test::RunCommand("MVR_THREEJS_DIR=" + dir.File("no-three") + " " + reconstruct, &out),
            0)
      << out;
  const std::string fallback = ReadFileToString(html);
  EXPECT_NE(fallback.find("data-state=\"unavailable\""), std::string::npos);
  EXPECT_EQ(fallback.find("id=\"mvr-view3d-data\""), std::string::npos);
  EXPECT_NE(fallback.find("report/sparse_cloud.png"), std::string::npos);
  EXPECT_LT(fallback.size(), page.size() / 4) << "three.js is not inlined";
  ASSERT_EQ(RunChromium(chromium, dir, html, "--dump-dom", &dom), 0);
  marks = HtmlAttributes(dom);
  EXPECT_EQ(marks.count("data-mvr-view3d"), 0u);
  EXPECT_EQ(marks.count("data-mvr-js-errors"), 0u) << marks["data-mvr-js-errors"];
}

}  // namespace
}  // namespace mvr
