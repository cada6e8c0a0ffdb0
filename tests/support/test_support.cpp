#include "test_support.h"

#include <unistd.h>

#include <array>
#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <filesystem>

namespace fs = std::filesystem;

namespace mvr::test {

TempDir::TempDir() {
  static std::atomic<int> counter{0};
  const fs::path base = fs::path(MVR_BINARY_DIR) / "test_tmp";
  fs::create_directories(base);
  path_ = (base / ("t" + std::to_string(getpid()) + "_" + std::to_string(counter++))).string();
  fs::remove_all(path_);
  fs::create_directories(path_);
}

TempDir::~TempDir() {
  if (std::getenv("MVR_KEEP_TEST_FILES")) return;
  std::error_code ec;
  fs::remove_all(path_, ec);
}

Eigen::MatrixXd NumericJacobian(const std::function<Eigen::VectorXd(const Eigen::VectorXd&)>& f,
                                const Eigen::VectorXd& x, double step) {
  const Eigen::VectorXd f0 = f(x);
  Eigen::MatrixXd J(f0.size(), x.size());
  for (int i = 0; i < x.size(); ++i) {
    const double h = step * std::max(1.0, std::abs(x[i]));
    Eigen::VectorXd xp = x, xm = x;
    xp[i] += h;
    xm[i] -= h;
    J.col(i) = (f(xp) - f(xm)) / (2.0 * h);
  }
  return J;
}

std::string SourceDir() {
  return MVR_SOURCE_DIR;
}
std::string BinaryDir() {
  return MVR_BINARY_DIR;
}

std::string MvreconBinary() {
  return (fs::path(MVR_BINARY_DIR) / "bin" / "mvrecon").string();
}

int RunCommand(const std::string& command, std::string* output) {
  output->clear();
  FILE* pipe = popen((command + " 2>&1").c_str(), "r");
  if (!pipe) return -1;
  std::array<char, 4096> buf;
  size_t n;
  while ((n = fread(buf.data(), 1, buf.size(), pipe)) > 0) output->append(buf.data(), n);
  const int status = pclose(pipe);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

bool Base64Decode(const std::string& text, std::string* bytes) {
  bytes->clear();
  if (text.size() % 4 != 0) return false;
  const auto value = [](char c) -> int {
    if (c >= 'A' && c <= 'Z') return c - 'A';
    if (c >= 'a' && c <= 'z') return c - 'a' + 26;
    if (c >= '0' && c <= '9') return c - '0' + 52;
    if (c == '+') return 62;
    if (c == '/') return 63;
    return -1;
  };
  for (size_t i = 0; i < text.size(); i += 4) {
    int padding = 0;
    unsigned v = 0;
    for (size_t k = 0; k < 4; ++k) {
      const char c = text[i + k];
      if (c == '=' && i + 4 == text.size() && k >= 2) {
        ++padding;
        v <<= 6;
        continue;
      }
      if (padding > 0) return false;  // data after '='
      const int d = value(c);
      if (d < 0) return false;
      v = v << 6 | static_cast<unsigned>(d);
    }
    for (int k = 0; k < 3 - padding; ++k)
      bytes->push_back(static_cast<char>((v >> (16 - 8 * k)) & 255));
  }
  return true;
}

std::string FixtureCacheDir() {
  const fs::path p = fs::path(MVR_BINARY_DIR) / "fixtures";
  fs::create_directories(p);
  return p.string();
}

}  // namespace mvr::test

// The tests' main: warnings and errors only, so that test output stays readable (MVR_TEST_LOG=info
// or debug shows more).
#include <gtest/gtest.h>

#include "mvr/core/logging.h"

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  const char* level = std::getenv("MVR_TEST_LOG");
  mvr::SetLogLevel(!level                          ? mvr::LogLevel::kWarning
                   : std::string(level) == "debug" ? mvr::LogLevel::kDebug
                                                   : mvr::LogLevel::kInfo);
  return RUN_ALL_TESTS();
}
