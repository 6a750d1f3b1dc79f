#pragma once
/// @file
/// The one way bench/ writes a result file: through a temporary file in the same folder and a
/// rename, so a reader (or a resumed experiment) never sees half a file.
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>

namespace backhoe {

/// Writes `text` to `path` atomically. Throws std::runtime_error naming the file when the folder
/// is not writable, the disk is full or the rename fails; the temporary file is then removed.
inline void write_atomically(const std::filesystem::path& path, const std::string& text) {
  namespace fs = std::filesystem;
  const fs::path tmp = path.parent_path() / ("." + path.filename().string() + ".tmp");
  {
    errno = 0;
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) {
      throw std::runtime_error("cannot write " + path.string() + ": cannot create " + tmp.string() +
                               (errno ? ": " + std::string(std::strerror(errno)) : ""));
    }
    out << text;
    out.flush();
    if (!out) {
      const int error = errno;  // e.g. ENOSPC on a full disk, EFBIG past RLIMIT_FSIZE
      out.close();
      std::error_code ec;
      fs::remove(tmp, ec);
      throw std::runtime_error("cannot write " + path.string() + ": writing " + tmp.string() +
                               " failed" + (error ? ": " + std::string(std::strerror(error)) : ""));
    }
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) {
    const std::string reason = ec.message();
    fs::remove(tmp, ec);
    throw std::runtime_error("cannot move " + tmp.string() + " to " + path.string() + ": " +
                             reason);
  }
}

}  // namespace backhoe
