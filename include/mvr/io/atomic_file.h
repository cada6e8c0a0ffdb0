// Writes that are never half-done: data goes to a temporary file beside the target, which is
// flushed, closed and renamed over the target only when the writer succeeded. A killed run leaves
// either the old file or the new one, never a truncated one (plus, at worst, a stray
// "*.tmp-*" file that later runs ignore and overwrite).
#pragma once

#include <functional>
#include <ostream>
#include <string>

namespace mvr {

// Calls writer(stream) on a temporary file and renames it to `path`. Creates the parent folder.
// If the writer throws or the stream fails, the temporary file is removed, the target is left
// untouched and an Error naming `path` is thrown (or the writer's exception rethrown).
void WriteFileAtomic(const std::string& path, const std::function<void(std::ostream&)>& writer);
void WriteStringAtomic(const std::string& path, const std::string& content);

// Whole file as a string; throws InputError naming the file if it cannot be read.
std::string ReadFileToString(const std::string& path);

// Renames a finished temporary directory into place (replacing an existing one), for stages that
// write a folder of files: write into TempDirFor(dir), then CommitDir(TempDirFor(dir), dir).
std::string TempDirFor(const std::string& dir);
void CommitDir(const std::string& temp_dir, const std::string& dir);

}  // namespace mvr
