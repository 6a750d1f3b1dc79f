#include "core/io/atomic_write.h"

#include <cerrno>
#include <cstring>
#include <fstream>
#include <stdexcept>

namespace backhoe {

namespace fs = std::filesystem;

namespace {

std::string reason(int error) { return error ? ": " + std::string(std::strerror(error)) : ""; }

}  // namespace

void write_through_temporary(const fs::path& path,
                             const std::function<void(const fs::path& tmp)>& write) {
  const fs::path tmp = path.parent_path() / ("." + path.filename().string() + ".tmp");
  std::error_code ec;
  try {
    write(tmp);
  } catch (...) {
    fs::remove(tmp, ec);
    throw;
  }
  fs::rename(tmp, path, ec);
  if (ec) {
    const std::string why = ec.message();
    fs::remove(tmp, ec);
    throw std::runtime_error("cannot move " + tmp.string() + " to " + path.string() + ": " + why);
  }
}

void write_atomically(const fs::path& path, const std::string& bytes) {
  write_through_temporary(path, [&](const fs::path& tmp) {
    errno = 0;
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) {
      throw std::runtime_error("cannot write " + path.string() + ": cannot create " + tmp.string() +
                               reason(errno));
    }
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    // The last buffered bytes reach the file only at the flush: checked before it, a full disk
    // would leave a truncated file behind a successful return.
    out.flush();
    if (!out) {
      const int error = errno;
      throw std::runtime_error("cannot write " + path.string() + ": writing " + tmp.string() +
                               " failed" + reason(error));
    }
  });
}

}  // namespace backhoe
