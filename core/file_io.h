#pragma once
// Output files and folders as INTERFACES.md promises them: a failed or interrupted write never
// leaves a partial file under its final name, every write error (a full disk, /dev/full, a closed
// pipe) is an error rather than a silent exit 0, and an output path of the wrong kind (a folder
// where a file goes, a file where a folder goes) is bad input (exit 2), said in one line.
#include <cstddef>
#include <functional>
#include <ostream>
#include <string>

namespace voxcam {

// Writes the output file `path` through `write`. A regular file (new or existing) is written to a
// temporary beside it, flushed and closed with every error checked, then renamed over `path`; a
// device, FIFO or socket (/dev/stdout, /dev/null, /dev/full) is written in place, since a rename
// would replace the device node, with the same checks; "-" is standard output. `what` names the
// output in messages ("moves file"). Throws InputError when `path` is a folder or its folder does
// not exist, ResourceError when writing fails (disk full); nothing is left under `path` (a regular
// file) or under the temporary. Exceptions from `write` propagate after the same clean-up.
void writeFileAtomic(const std::string& path, const std::function<void(std::ostream&)>& write,
                     const std::string& what = "file");
void writeFileAtomic(const std::string& path, const void* data, size_t size,
                     const std::string& what = "file");

// Creates the output folder `path` and its parents. Throws InputError naming `what` and the path
// when it, or one of its parents, exists and is not a folder, or when it cannot be created.
void ensureOutputDir(const std::string& path, const std::string& what = "output folder");

// Checks, before any work, that `path` can be an output file: not an existing folder, and its
// folder exists. `option` names it in the message ("-o"). Throws InputError.
void checkOutputFilePath(const std::string& path, const std::string& option);
// Checks, before any work, that `path` can be an output folder: it and its existing parents are
// folders. Throws InputError.
void checkOutputDirPath(const std::string& path, const std::string& option);

// Flushes standard output (C and C++ streams) and throws ResourceError "error writing standard
// output: <reason>" when any write to it failed (stdout redirected to a full disk, /dev/full).
void flushStdout();

}  // namespace voxcam
