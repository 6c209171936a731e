#pragma once
// Shared by the libFuzzer targets: the contract under test is that bad input ends in a voxcam
// error with exit code 2 (InputError, UsageError, ResourceError, NotImplementedError). Anything
// else that escapes — another exception (the CLI's exit 3 "internal"), a crash, a sanitizer
// report, a timeout — is a finding: abort() so libFuzzer keeps the input.
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <string>

#include "core/errors.h"
#include "core/progress.h"

namespace voxcam::fuzz {

template <class F>
void expectClean(F&& f) {
  try {
    f();
  } catch (const voxcam::Error& e) {
    if (e.exitCode() != 2) {
      std::fprintf(stderr, "fuzz: voxcam error with exit code %d: %s\n", e.exitCode(),
                   e.line().c_str());
      std::abort();
    }
    // The one-line contract: no line breaks in the message.
    if (e.line().find('\n') != std::string::npos) {
      std::fprintf(stderr, "fuzz: multi-line error: %s\n", e.line().c_str());
      std::abort();
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "fuzz: non-voxcam exception (exit 3 in the CLI): %s\n", e.what());
    std::abort();
  }
}

// Progress output off: the fuzzer runs millions of inputs.
inline void quiet() {
  static const bool once = [] {
    voxcam::setProgressMode(voxcam::ProgressMode::Quiet);
    return true;
  }();
  (void)once;
}

}  // namespace voxcam::fuzz
