#pragma once
// granum's version (the one place it is written: CMakeLists.txt reads it from here) and the
// compiler a program was built with, for the provenance a result file records.

#define GRANUM_VERSION_MAJOR 0
#define GRANUM_VERSION_MINOR 1
#define GRANUM_VERSION_PATCH 0

#define GRANUM_DETAIL_STRINGIFY_VALUE(x) #x
#define GRANUM_DETAIL_STRINGIFY(x) GRANUM_DETAIL_STRINGIFY_VALUE(x)

namespace granum {

/// "major.minor.patch".
inline constexpr const char* version =
    GRANUM_DETAIL_STRINGIFY(GRANUM_VERSION_MAJOR) "." GRANUM_DETAIL_STRINGIFY(
        GRANUM_VERSION_MINOR) "." GRANUM_DETAIL_STRINGIFY(GRANUM_VERSION_PATCH);

/// The compiler of the translation unit that asks, with its version and the C++ standard
/// (internal linkage: translation units built by different compilers each see their own).
constexpr const char* compiler =
#if defined(__clang__)
    "Clang " __clang_version__
#elif defined(__GNUC__)
    "GCC " __VERSION__
#elif defined(_MSC_VER)
    "MSVC " GRANUM_DETAIL_STRINGIFY(_MSC_FULL_VER)
#else
    "unknown compiler"
#endif
    ", C++ " GRANUM_DETAIL_STRINGIFY(__cplusplus);

/// The build type and every compile flag of a program built with granum's CMake, which defines
/// GRANUM_BUILD_TYPE and GRANUM_BUILD_FLAGS for its programs; null otherwise (internal linkage,
/// as compiler).
#if defined(GRANUM_BUILD_FLAGS)
constexpr const char* build_type = GRANUM_BUILD_TYPE;
constexpr const char* build_flags = GRANUM_BUILD_FLAGS;
#else
constexpr const char* build_type = nullptr;
constexpr const char* build_flags = nullptr;
#endif

}  // namespace granum
