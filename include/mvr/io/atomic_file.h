// Writes that are never half-done: data goes to a temporary file beside the target, which is
// flushed, closed and renamed over the target only when the writer succeeded. A killed run leaves
// either the old file or the new one, never a truncated one (plus, at worst, a stray
// "*.tmp-*" file, which the next run on the workspace removes: RemoveStaleTemporaries).
#pragma once

#include <functional>
#include <ostream>
#include <string>
#include <vector>

#include "mvr/core/error.h"

namespace mvr {

// A file or folder that could not be written (no space, no permission, a file where a folder
// must be). Controllers that go on past a bad input item (a corrupt image) do not go on past
// this: a stage with an unwritten output has failed.
class WriteError : public Error {
 public:
  WriteError(const std::string& path, const std::string& message)
      : Error(path + ": " + message), path_(path), reason_(message) {}
  const std::string& path() const { return path_; }
  const std::string& reason() const { return reason_; }  // what() without the path

 private:
  std::string path_;
  std::string reason_;
};

// Calls writer(stream) on a temporary file and renames it to `path`. Creates the parent folder.
// If the writer throws or the stream fails, the temporary file is removed, the target is left
// untouched and a WriteError naming `path` is thrown (or the writer's exception rethrown).
void WriteFileAtomic(const std::string& path, const std::function<void(std::ostream&)>& writer);
void WriteStringAtomic(const std::string& path, const std::string& content);

// Whole file as a string; throws InputError naming the file if it cannot be read.
std::string ReadFileToString(const std::string& path);

// Renames a finished temporary directory into place (replacing an existing one), for stages that
// write a folder of files: write into TempDirFor(dir), then CommitDir(TempDirFor(dir), dir).
std::string TempDirFor(const std::string& dir);
void CommitDir(const std::string& temp_dir, const std::string& dir);
// Like CommitDir, but file by file: every file below temp_dir is renamed to the same place below
// dir (replacing a file of that name), and temp_dir is removed. Files of dir that temp_dir does
// not have are left alone (a user's file in a workspace folder). Throws WriteError naming the
// path that could not be made (e.g. a file where a folder must be).
void MergeDirInto(const std::string& temp_dir, const std::string& dir);

// A folder of files written as a whole and merged into dir: writer(temp) fills TempDirFor(dir),
// then MergeDirInto(temp, dir). If the writer throws, the temporary folder is removed (its space
// is free again for what the run writes next) and a WriteError names the file's place below dir,
// not the temporary folder; dir is left as it was.
void WriteDirMerged(const std::string& dir,
                    const std::function<void(const std::string& temp_dir)>& writer);

// The names the writers above give their temporaries: files NAME.tmp-PID-N (WriteFileAtomic),
// folders .NAME.tmp-PID (TempDirFor), .NAME.tmp-PID-N (a render's, synth's RenderScene) and
// NAME.old-PID (CommitDir's old folder).
bool IsStaleTemporaryName(const std::string& name, bool is_directory);
// Removes what a killed writer left below dir: every file and folder with such a name. Only for a
// folder no other writer uses now (the caller holds its lock). Returns the paths removed.
std::vector<std::string> RemoveStaleTemporaries(const std::string& dir);

}  // namespace mvr
