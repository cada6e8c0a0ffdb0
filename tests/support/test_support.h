// Helpers for mvrecon's tests: scratch folders and numeric differentiation.
#pragma once

#include <functional>
#include <string>

#include <Eigen/Core>

namespace mvr::test {

// A fresh, empty folder below the build tree, removed when the object goes out of scope (kept
// when MVR_KEEP_TEST_FILES is set, for debugging).
class TempDir {
 public:
  TempDir();
  ~TempDir();
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const std::string& path() const { return path_; }
  std::string File(const std::string& name) const { return path_ + "/" + name; }

 private:
  std::string path_;
};

// Central-difference Jacobian of f: R^n -> R^m at x (m x n).
Eigen::MatrixXd NumericJacobian(const std::function<Eigen::VectorXd(const Eigen::VectorXd&)>& f,
                                const Eigen::VectorXd& x, double step = 1e-6);

// Path of the built mvrecon binary, and a helper that runs a shell command, capturing stdout and
// stderr together; returns the exit status.
std::string MvreconBinary();
// The source tree (datasets-synthetic/ lives there) and the build tree. Functions, not macros:
// a path baked into every test file would defeat ccache across clones.
std::string SourceDir();
std::string BinaryDir();
int RunCommand(const std::string& command, std::string* output);

// RFC 4648 base64 decoded, written apart from the library's encoder so that a test compares the
// two; false on a character outside the alphabet or a length that is not a multiple of 4.
bool Base64Decode(const std::string& text, std::string* bytes);

// Folder for cached rendered scenes and other expensive fixtures shared between tests.
std::string FixtureCacheDir();

}  // namespace mvr::test
