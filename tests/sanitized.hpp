// Whether the tests are built with AddressSanitizer or ThreadSanitizer (they are built like the
// program). CI runs the whole suite twice: in Release, where the sweeps check every case, and
// under the sanitizers, which look for memory errors and undefined behaviour. A sweep that runs
// one code path over many random cases reaches that path in its first cases, so under a
// sanitizer it runs a share of them (`sanitized_share`); every test still runs. A sanitizer's
// shadow memory and its quarantine of freed blocks are resident memory that is not the
// program's, so peak-memory assertions do not apply there.
#pragma once

namespace saddle::test {

#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
inline constexpr bool kSanitizedBuild = true;
#else
inline constexpr bool kSanitizedBuild = false;
#endif

// `n` cases in a Release build; `n / divisor` (at least one) under a sanitizer.
constexpr long sanitized_share(long n, long divisor) {
  if (!kSanitizedBuild) return n;
  return n / divisor > 0 ? n / divisor : 1;
}

}  // namespace saddle::test
