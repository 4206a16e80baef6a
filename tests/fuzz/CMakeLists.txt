# libFuzzer targets (GRANUM_FUZZ=ON, Clang only; the fuzz preset configures one).
# Each reader has a target fuzz_<name> from fuzz_<name>.cpp, seeds in corpus/<name>/ and
# optionally a libFuzzer dictionary <name>.dict; scripts/fuzz runs every target it finds.
if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "GRANUM_FUZZ needs Clang's libFuzzer, not ${CMAKE_CXX_COMPILER_ID}: "
                      "configure with --preset fuzz (clang++-14)")
endif()

set(granum_fuzz_sanitizers -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all)

function(granum_add_fuzzer name)
  add_executable(fuzz_${name} fuzz_${name}.cpp)
  target_link_libraries(fuzz_${name} PRIVATE granum::granum granum_warnings)
  target_compile_options(fuzz_${name} PRIVATE ${granum_fuzz_sanitizers} -fno-omit-frame-pointer)
  target_link_options(fuzz_${name} PRIVATE ${granum_fuzz_sanitizers})
endfunction()

granum_add_fuzzer(packing_csv)
granum_add_fuzzer(checkpoint)
