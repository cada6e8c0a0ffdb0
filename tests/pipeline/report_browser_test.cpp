// report.html in a real browser: the smoke scene reconstructed (two stereo pairs), its report
// opened in headless Chromium with SwiftShader's software WebGL, the page's markers read from the
// DOM and the screenshot's 3-D canvas checked for the model. Skipped without Debian's chromium or
// libjs-three; the fallback without three.js is checked by pointing MVR_THREEJS_DIR elsewhere.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <regex>
#include <string>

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

// The smoke scene reconstructed once for the tests below: two stereo pairs (a fused cloud in well
// under a second) and a coarse hull, a short run that has every layer of the view and every
// kind of picture.
class ReportHtml : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new test::TempDir;
    const std::string config = dir_->File("c.json");
    std::ofstream(config) << R"({"stereo": {"pairs": "model", "max_pairs": 2},
                                 "hull": {"resolution": 64}})";
    reconstruct_ = new std::string(test::MvreconBinary() + " -q reconstruct " + test::SourceDir() +
                                   "/datasets-synthetic/smoke.json --out " + Workspace() +
                                   " --config " + config + " --threads 2 2>&1");
    ran_ = test::RunCommand(*reconstruct_, &log_) == 0;
  }
  static void TearDownTestSuite() {
    delete dir_;
    delete reconstruct_;
  }
  static std::string Workspace() { return dir_->File("ws"); }
  void SetUp() override { ASSERT_TRUE(ran_) << log_; }

  static test::TempDir* dir_;
  static std::string* reconstruct_;
  static bool ran_;
  static std::string log_;
};
test::TempDir* ReportHtml::dir_ = nullptr;
std::string* ReportHtml::reconstruct_ = nullptr;
bool ReportHtml::ran_ = false;
std::string ReportHtml::log_;

// The value of attribute `name` in the tag that starts at `tag`; empty if it has none.
std::string Attribute(const std::string& page, size_t tag, const std::string& name) {
  const size_t end = page.find('>', tag);
  const size_t at = page.find(" " + name + "=\"", tag);
  if (at == std::string::npos || at > end) return "";
  const size_t from = at + name.size() + 3;
  return page.substr(from, page.find('"', from) - from);
}

TEST_F(ReportHtml, OneSelfContainedFileWithBoundedPictures) {
  const std::string page = ReadFileToString(Workspace() + "/report.html");
  // Nothing is loaded from a file or the network: every quoted src= and href= attribute is a
  // data: URI or a fragment of the page itself (three.js's own `image.src=url` is code, unused).
  // Scanned by hand: std::regex recurses per character and overflows the stack on 2 MB.
  size_t links = 0;
  for (const std::string attribute : {"src=", "href="}) {
    for (size_t at = page.find(attribute); at != std::string::npos;
         at = page.find(attribute, at + 1)) {
      if (at > 0 && std::isalnum(static_cast<unsigned char>(page[at - 1]))) continue;
      const char quote = page[at + attribute.size()];
      if (quote != '"' && quote != '\'') continue;
      const std::string target = page.substr(at + attribute.size() + 1, 12);
      ++links;
      EXPECT_TRUE(target.rfind("data:image/", 0) == 0 || target.rfind("#", 0) == 0)
          << page.substr(at, 60);
    }
  }
  EXPECT_EQ(page.find("<link"), std::string::npos);
  EXPECT_EQ(page.find("<iframe"), std::string::npos);
  EXPECT_GT(links, 0u);
  EXPECT_EQ(page.find("url("), std::string::npos) << "no CSS reference to a file";
  // Every picture decodes to an image of the size its tag says, and the pictures together stay
  // small (the file's bulk is three.js and the 3-D view's data).
  size_t pictures = 0, picture_bytes = 0;
  std::map<std::string, size_t> kinds;
  for (size_t at = page.find("<img "); at != std::string::npos; at = page.find("<img ", at + 1)) {
    const std::string src = Attribute(page, at, "src");
    const size_t comma = src.find(";base64,");
    ASSERT_NE(comma, std::string::npos) << src.substr(0, 40);
    std::string bytes;
    ASSERT_TRUE(test::Base64Decode(src.substr(comma + 8), &bytes));
    const BitmapU8 image = DecodeBitmap(bytes, "picture " + std::to_string(pictures), 3);
    EXPECT_EQ(std::to_string(image.width), Attribute(page, at, "width"));
    EXPECT_EQ(std::to_string(image.height), Attribute(page, at, "height"));
    EXPECT_LE(image.width, 1000);
    EXPECT_LT(src.size(), 120'000u) << "one picture";
    ++kinds[src.substr(0, comma)];
    ++pictures;
    picture_bytes += src.size();
  }
  // Keypoints, matches, sparse cloud, two depth maps, hull.
  EXPECT_EQ(pictures, 6u);
  EXPECT_LT(picture_bytes, 400'000u);
  EXPECT_LT(page.size(), 4'000'000u);
  EXPECT_FALSE(fs::exists(Workspace() + "/report/sparse_cloud.png")) << "no picture beside it";
  // The captions: how many of how many keypoints and matches are drawn, in the two colours.
  EXPECT_NE(page.find("keypoints of 0000.png: 300 of "), std::string::npos);
  const std::regex kMatchCaption(
      "matches of 0000.png and 0001.png \\([a-z]+\\): <span style=\"color:rgb\\(40,200,60\\)\">"
      "&#9632;</span> ([0-9,]+) of ([0-9,]+) inliers and <span "
      "style=\"color:rgb\\(230,40,40\\)\">&#9632;</span> ([0-9,]+) of ([0-9,]+) outliers drawn");
  const size_t caption = page.find("matches of 0000.png and 0001.png");
  ASSERT_NE(caption, std::string::npos);
  const std::string caption_text = page.substr(caption, 400);
  std::smatch m;
  ASSERT_TRUE(std::regex_search(caption_text, m, kMatchCaption)) << caption_text;
  const auto number = [](std::string s) {
    s.erase(std::remove(s.begin(), s.end(), ','), s.end());
    return std::stoi(s);
  };
  EXPECT_GT(number(m[1]), 0);
  EXPECT_LE(number(m[1]) + number(m[3]), 200);
  EXPECT_LE(number(m[1]), number(m[2]));
  EXPECT_LE(number(m[3]), number(m[4]));
}

TEST_F(ReportHtml, ThreeDViewRendersTheModelInChromium) {
  const std::string chromium = FindChromium();
  if (chromium.empty()) GTEST_SKIP() << "chromium is not installed (scripts/setup.sh)";
  if (!fs::exists(std::string(MVR_THREEJS_DIR) + "/three.min.js")) {
    GTEST_SKIP() << "libjs-three is not installed (scripts/setup.sh)";
  }
  test::TempDir& dir = *dir_;
  const std::string ws = Workspace();
  const std::string& reconstruct = *reconstruct_;
  std::string out;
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
  EXPECT_NE(fallback.find("the sparse cloud ("), std::string::npos);
  EXPECT_LT(fallback.size(), page.size() / 4) << "three.js is not inlined";
  ASSERT_EQ(RunChromium(chromium, dir, html, "--dump-dom", &dom), 0);
  marks = HtmlAttributes(dom);
  EXPECT_EQ(marks.count("data-mvr-view3d"), 0u);
  EXPECT_EQ(marks.count("data-mvr-js-errors"), 0u) << marks["data-mvr-js-errors"];
}

}  // namespace
}  // namespace mvr
