// report.html in a headless Chromium (Debian `chromium`), opened from file:// with every
// network request sent to a dead proxy: no console message, a drawn canvas, and the joint
// slider moving the part on screen; a no-result folder's page says why. Skipped only when
// chromium is absent (scripts/setup-deps.sh installs it).
#include <gtest/gtest.h>
#include <png.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "test_helpers.hpp"

namespace {

namespace fs = std::filesystem;
using jointscan::test::run_jointscan;
using jointscan::test::TempDir;

constexpr const char* kChromium = "/usr/bin/chromium";
constexpr int kWidth = 1100, kHeight = 700, kPanelWidth = 500;  // the template's side panel

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// Runs headless Chromium on `url` with `mode` (--screenshot=FILE or --dump-dom) and returns
// its stdout; its stderr (where the page's console messages are logged) goes to `log`.
std::string chromium(const TempDir& dir, const std::string& url, const std::string& mode, const fs::path& log) {
  static int run = 0;
  const fs::path profile = dir.path() / ("profile" + std::to_string(run++));
  const fs::path out = dir.path() / "chromium.out";
  const std::string cmd =
      std::string(kChromium) +
      " --headless --no-sandbox --disable-gpu --disable-quic --no-first-run --disable-background-networking"
      " --disable-component-update --disable-sync --user-data-dir=\"" + profile.string() + "\""
      " --enable-unsafe-swiftshader --proxy-server=http://127.0.0.1:9 --host-resolver-rules=\"MAP * ~NOTFOUND\""
      " --enable-logging=stderr --v=0 --hide-scrollbars --virtual-time-budget=20000"
      " --window-size=" + std::to_string(kWidth) + "," + std::to_string(kHeight) + " " + mode + " \"" + url +
      "\" >\"" + out.string() + "\" 2>\"" + log.string() + "\" </dev/null";
  EXPECT_EQ(std::system(cmd.c_str()), 0) << cmd << "\n" << slurp(log);
  return slurp(out);
}

// The page's console messages (and uncaught errors) in Chromium's log, less the software GL
// driver's performance notes (the screenshot's read-back), which come from no page script.
std::string console_lines(const fs::path& log) {
  std::istringstream in(slurp(log));
  std::string line, found;
  while (std::getline(in, line))
    if (line.find(":CONSOLE") != std::string::npos && line.find("GL Driver Message") == std::string::npos)
      found += line + "\n";
  return found;
}

struct Image {
  int width = 0, height = 0;
  std::vector<unsigned char> rgba;
};

Image read_png(const fs::path& path) {
  Image image;
  png_image png{};
  png.version = PNG_IMAGE_VERSION;
  if (!png_image_begin_read_from_file(&png, path.c_str())) return image;
  png.format = PNG_FORMAT_RGBA;
  image.rgba.resize(PNG_IMAGE_SIZE(png));
  if (!png_image_finish_read(&png, nullptr, image.rgba.data(), 0, nullptr)) return {};
  image.width = static_cast<int>(png.width);
  image.height = static_cast<int>(png.height);
  return image;
}

// Pixels of the 3-D view (left of the panel) not white, and those that differ between two shots.
int drawn_pixels(const Image& a) {
  int n = 0;
  for (int y = 0; y < a.height; ++y)
    for (int x = 0; x < a.width - kPanelWidth; ++x) {
      const unsigned char* p = &a.rgba[4 * (y * a.width + x)];
      n += p[0] < 235 || p[1] < 235 || p[2] < 235;
    }
  return n;
}

int changed_pixels(const Image& a, const Image& b) {
  int n = 0;
  for (int y = 0; y < a.height; ++y)
    for (int x = 0; x < a.width - kPanelWidth; ++x) {
      const unsigned char* p = &a.rgba[4 * (y * a.width + x)];
      const unsigned char* q = &b.rgba[4 * (y * b.width + x)];
      n += std::abs(p[0] - q[0]) + std::abs(p[1] - q[1]) + std::abs(p[2] - q[2]) > 30;
    }
  return n;
}

TEST(ReportHtml, PliersPageIsOfflineDrawnAndItsSliderMovesThePart) {
  if (!fs::exists(kChromium)) GTEST_SKIP() << kChromium << " is not installed";
  TempDir dir("report_html");
  const fs::path out = dir.path() / "out";
  const auto r = run_jointscan("process --quiet --units mm \"" + jointscan::test::testdata("pliers") + "\" -o \"" +
                               out.string() + "\"");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const fs::path html = out / "report.html";
  ASSERT_TRUE(fs::exists(html));
  std::cout << "report.html: " << fs::file_size(html) << " bytes\n";
  const auto report = nlohmann::json::parse(slurp(out / "report.json"));
  double lo = 0, hi = 0;
  for (const auto& s : report["scans"]) {
    lo = std::min(lo, s["joint_angle_deg"].get<double>());
    hi = std::max(hi, s["joint_angle_deg"].get<double>());
  }
  ASSERT_GT(hi - lo, 10.0);

  const std::string url = "file://" + fs::absolute(html).string();
  const fs::path at_lo = dir.path() / "lo.png", at_hi = dir.path() / "hi.png";
  const fs::path log_lo = dir.path() / "lo.log", log_hi = dir.path() / "hi.log";
  chromium(dir, url + "#joint=" + std::to_string(lo), "--screenshot=\"" + at_lo.string() + "\"", log_lo);
  chromium(dir, url + "#joint=" + std::to_string(hi), "--screenshot=\"" + at_hi.string() + "\"", log_hi);
  EXPECT_EQ(console_lines(log_lo) + console_lines(log_hi), "");
  const Image a = read_png(at_lo), b = read_png(at_hi);
  ASSERT_EQ(a.width, kWidth);
  ASSERT_EQ(b.width, kWidth);
  const int view_pixels = (kWidth - kPanelWidth) * kHeight;
  // The object fills a good part of the view (not a blank or cleared canvas) ...
  EXPECT_GT(drawn_pixels(a), view_pixels / 20);
  // ... and the slider's two ends put the moving part in visibly different places.
  EXPECT_GT(changed_pixels(a, b), view_pixels / 200);

  // The page's DOM after its script ran: every scan in the table.
  const std::string dom = chromium(dir, url, "--dump-dom", dir.path() / "dom.log");
  EXPECT_NE(dom.find("data-ready=\"1\""), std::string::npos);
  for (const auto& s : report["scans"]) EXPECT_NE(dom.find(s["file"].get<std::string>()), std::string::npos);
}

// Two copies of one scan: no joint motion, exit 1, and a page that says why.
TEST(ReportHtml, NoResultPageSaysWhy) {
  if (!fs::exists(kChromium)) GTEST_SKIP() << kChromium << " is not installed";
  TempDir dir("report_html_none");
  const fs::path scans = dir.path() / "scans";
  fs::create_directories(scans);
  for (const char* name : {"a.ply", "b.ply"})
    fs::copy_file(jointscan::test::testdata("pliers/scan_00.ply"), scans / name);
  const fs::path out = dir.path() / "out";
  const auto r = run_jointscan("process --quiet \"" + scans.string() + "\" -o \"" + out.string() + "\"");
  ASSERT_EQ(r.exit_code, 1) << r.err;
  const std::string url = "file://" + fs::absolute(out / "report.html").string();
  const fs::path log = dir.path() / "dom.log";
  const std::string dom = chromium(dir, url, "--dump-dom", log);
  EXPECT_EQ(console_lines(log), "");
  EXPECT_NE(dom.find("No result: "), std::string::npos) << dom.substr(0, 2000);
  EXPECT_NE(dom.find("b.ply"), std::string::npos);
}

}  // namespace
