// libFuzzer entry point of one fuzz target (tests/fuzz/targets.h), chosen at compile time by
// BACKHOE_FUZZ_TARGET (its name). Built only with BACKHOE_FUZZ=ON (clang, -fsanitize=fuzzer).
// The target rejects bad input through the loader's documented exception; anything else that
// escapes (another exception type, a sanitizer report, a contract violation) ends the run with
// the input saved as a crash artifact.
#include <spdlog/spdlog.h>

#include <cstdio>
#include <cstdlib>

#include "tests/fuzz/targets.h"

namespace {
const backhoe::fuzz::Target& target() {
  static const backhoe::fuzz::Target& t = backhoe::fuzz::find_target(BACKHOE_FUZZ_TARGET);
  return t;
}
}  // namespace

extern "C" int LLVMFuzzerInitialize(int* /*argc*/, char*** /*argv*/) {
  // Loaders may log warnings for odd but accepted input; at fuzzing rates that is only noise.
  spdlog::set_level(spdlog::level::off);
  (void)target();
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const backhoe::fuzz::Outcome outcome = target().run(data, size);
  if (!outcome.contract_violation.empty()) {
    std::fprintf(stderr, "fuzz target %s: contract violation: %s\n", target().name,
                 outcome.contract_violation.c_str());
    std::abort();
  }
  return 0;
}
