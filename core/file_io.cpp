#include "core/file_io.h"

#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>

#include "core/errors.h"

namespace voxcam {

namespace fs = std::filesystem;

namespace {

// What `path` is now: none, a folder, a regular file, or something else (device, FIFO, socket).
enum class Kind { None, Folder, Regular, Special };

Kind kindOf(const std::string& path) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) return Kind::None;
  if (S_ISDIR(st.st_mode)) return Kind::Folder;
  if (S_ISREG(st.st_mode)) return Kind::Regular;
  return Kind::Special;
}

// The folder an output file goes in ("." for a bare name).
fs::path folderOf(const std::string& path) {
  const fs::path parent = fs::path(path).parent_path();
  return parent.empty() ? fs::path(".") : parent;
}

// The nearest existing ancestor of `path` when it is not a folder (a file where a folder must
// be), else empty.
fs::path nonFolderAncestor(const std::string& path) {
  for (fs::path p = fs::path(path).parent_path(); !p.empty(); p = p.parent_path()) {
    const Kind k = kindOf(p.string());
    if (k == Kind::Folder) return {};
    if (k != Kind::None) return p;
    if (p == p.parent_path()) break;
  }
  return {};
}

void checkFileTarget(const std::string& path, const std::string& what) {
  if (path.empty()) throw InputError("empty path for the " + what);
  if (kindOf(path) == Kind::Folder) throw InputError(what + " path is a folder", path);
  const fs::path folder = folderOf(path);
  const Kind k = kindOf(folder.string());
  if (k == Kind::None)
    throw InputError(what + ": folder " + folder.string() + " does not exist", path);
  if (k != Kind::Folder) throw InputError(what + ": " + folder.string() + " is not a folder", path);
}

// Flushes and closes `f`, throwing ResourceError when a write, the flush or the close failed.
// errno then holds the reason from the failing call (ENOSPC for a full disk): the caller clears
// it before writing, and it is not cleared here, since a write may already have failed.
void finish(std::ofstream& f, const std::string& path, const std::string& what) {
  f.flush();
  if (f) f.close();
  if (!f || f.is_open()) {
    const int err = errno;
    throw ResourceError(
        "error writing " + what + (err ? std::string(": ") + std::strerror(err) : ""), path);
  }
}

void writeInPlace(const std::string& path, const std::function<void(std::ostream&)>& write,
                  const std::string& what) {
  std::ofstream f(path, std::ios::binary | std::ios::out);
  if (!f) throw InputError("cannot open " + what + ": " + std::strerror(errno), path);
  errno = 0;
  write(f);
  finish(f, path, what);
}

}  // namespace

void writeFileAtomic(const std::string& path, const std::function<void(std::ostream&)>& write,
                     const std::string& what) {
  if (path == "-") {
    write(std::cout);
    flushStdout();
    return;
  }
  checkFileTarget(path, what);
  if (kindOf(path) == Kind::Special) return writeInPlace(path, write, what);

  // Beside the target (a rename across file systems would fail), unique per process so two
  // commands writing the same output do not share one temporary.
  const std::string tmp = path + ".tmp" + std::to_string(::getpid());
  auto drop = [&] {
    std::error_code ec;
    fs::remove(tmp, ec);
  };
  {
    std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
    if (!f) throw InputError("cannot write " + what + ": " + std::strerror(errno), path);
    try {
      errno = 0;
      write(f);
      finish(f, path, what);
    } catch (...) {
      if (f.is_open()) f.close();
      drop();
      throw;
    }
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) {
    drop();
    throw ResourceError("cannot move " + what + " into place: " + ec.message(), path);
  }
}

void writeFileAtomic(const std::string& path, const void* data, size_t size,
                     const std::string& what) {
  writeFileAtomic(
      path,
      [&](std::ostream& o) { o.write(static_cast<const char*>(data), std::streamsize(size)); },
      what);
}

void ensureOutputDir(const std::string& path, const std::string& what) {
  if (path.empty()) throw InputError("empty path for the " + what);
  const Kind k = kindOf(path);
  if (k == Kind::Folder) return;
  if (k != Kind::None) throw InputError(what + " exists and is not a folder", path);
  std::error_code ec;
  fs::create_directories(path, ec);
  if (ec) {
    // ENOTDIR: a parent is a file; say which one rather than the library's generic message.
    if (const fs::path p = nonFolderAncestor(path); !p.empty())
      throw InputError("cannot create " + what + ": " + p.string() + " is not a folder", path);
    throw InputError("cannot create " + what + ": " + ec.message(), path);
  }
}

void checkOutputFilePath(const std::string& path, const std::string& option) {
  if (path == "-") return;
  checkFileTarget(path, option + " output");
}

void checkOutputDirPath(const std::string& path, const std::string& option) {
  if (path.empty()) throw InputError("empty path for " + option);
  const Kind k = kindOf(path);
  if (k == Kind::Folder) return;
  if (k != Kind::None) throw InputError(option + " output folder exists and is not a folder", path);
  if (const fs::path p = nonFolderAncestor(path); !p.empty())
    throw InputError(option + " output folder: " + p.string() + " is not a folder", path);
}

void flushStdout() {
  errno = 0;
  std::cout.flush();
  const bool cppOk = bool(std::cout);
  const bool cOk = std::fflush(stdout) == 0 && !std::ferror(stdout);
  if (!cppOk || !cOk) {
    const int err = errno;
    std::cout.clear();
    std::clearerr(stdout);
    throw ResourceError(std::string("error writing standard output") +
                        (err ? std::string(": ") + std::strerror(err) : ""));
  }
}

}  // namespace voxcam
