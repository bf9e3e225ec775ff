#pragma once
// Whether this test program is built with AddressSanitizer: g++ defines __SANITIZE_ADDRESS__,
// clang (the shared sanitizer build of scripts/sanitize.sh) answers __has_feature.

namespace panoman::testsan {

#if defined(__SANITIZE_ADDRESS__)
inline constexpr bool kAddressSanitizer = true;
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
inline constexpr bool kAddressSanitizer = true;
#else
inline constexpr bool kAddressSanitizer = false;
#endif
#else
inline constexpr bool kAddressSanitizer = false;
#endif

}  // namespace panoman::testsan
