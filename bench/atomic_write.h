#pragma once
/// @file
/// The one way bench/ writes a result file: through a temporary file in the same folder and a
/// rename, so a reader (or a resumed experiment) never sees half a file.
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
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw std::runtime_error("cannot write " + tmp.string());
    out << text;
    out.flush();
    if (!out) {
      out.close();
      std::error_code ec;
      fs::remove(tmp, ec);
      throw std::runtime_error("failed writing " + tmp.string());
    }
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) {
    fs::remove(tmp, ec);
    throw std::runtime_error("cannot move " + tmp.string() + " to " + path.string());
  }
}

}  // namespace backhoe
