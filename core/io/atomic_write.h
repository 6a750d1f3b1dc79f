#pragma once
/// @file
/// The one way backhoe-bench writes a file: to a temporary file in the same folder, flushed and
/// checked, then renamed over the target. A reader (or a resumed experiment) never sees half a
/// file, a full disk or an unwritable folder is an error naming the path, and no temporary file
/// is left behind.
#include <filesystem>
#include <functional>
#include <string>

namespace backhoe {

/// Writes `bytes` to `path` atomically (binary, no newline translation). Throws
/// std::runtime_error naming the file and the system's reason when the folder is not writable,
/// the disk is full (ENOSPC, or EFBIG past RLIMIT_FSIZE) or the rename fails; the temporary file
/// (".<name>.tmp" beside `path`) is then removed and an earlier `path` is left as it was.
void write_atomically(const std::filesystem::path& path, const std::string& bytes);

/// The mechanism under write_atomically, for writers that write a file themselves (PCL's): calls
/// `write(tmp)` with the temporary path (".<name>.tmp" beside `path`) and renames it over `path`
/// when `write` returns. When `write` throws, the temporary file is removed and the exception
/// propagates; a failed rename throws std::runtime_error naming both paths.
void write_through_temporary(const std::filesystem::path& path,
                             const std::function<void(const std::filesystem::path& tmp)>& write);

}  // namespace backhoe
