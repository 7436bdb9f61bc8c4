# The ishape C99 library: a static library usable on its own (add_subdirectory(c)) or as part
# of the Python package's build. Options:
#   ISHAPE_TESTS     build the C tests and register them with CTest (default ON at top level)
#   ISHAPE_FUZZ      build the libFuzzer harness (clang only)
#   ISHAPE_SANITIZE  build everything with AddressSanitizer and UndefinedBehaviorSanitizer
#   ISHAPE_VECTORS_DIR  folder of the shared test vectors (*.txt) the C tests check
cmake_minimum_required(VERSION 3.15)
project(ishape VERSION 0.1.0 LANGUAGES C)

if(CMAKE_SOURCE_DIR STREQUAL CMAKE_CURRENT_SOURCE_DIR)
  set(_ishape_top ON)
else()
  set(_ishape_top OFF)
endif()
option(ISHAPE_TESTS "Build the ishape C tests" ${_ishape_top})
option(ISHAPE_FUZZ "Build the libFuzzer harness (clang)" OFF)
option(ISHAPE_SANITIZE "Build with ASan and UBSan" OFF)
set(ISHAPE_VECTORS_DIR "${CMAKE_CURRENT_SOURCE_DIR}/../tests/vectors"
    CACHE PATH "Folder of the shared test vectors")

add_library(ishape STATIC
  src/digital_f64.c src/digital_f32.c src/sos_f64.c src/sos_f32.c)
target_include_directories(ishape PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:include>)
set_target_properties(ishape PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF
                                        POSITION_INDEPENDENT_CODE ON)
if(CMAKE_C_COMPILER_ID MATCHES "GNU|Clang")
  target_compile_options(ishape PRIVATE -Wall -Wextra -pedantic -Wshadow -Wconversion)
  if(ISHAPE_TESTS)
    target_compile_options(ishape PRIVATE -Werror)
  endif()
  # No fused multiply-add: the results must equal the Python reference bit for bit.
  target_compile_options(ishape PRIVATE -ffp-contract=off)
  if(NOT CMAKE_BUILD_TYPE OR CMAKE_BUILD_TYPE STREQUAL "Release")
    target_compile_options(ishape PRIVATE -O3)
  endif()
endif()
if(ISHAPE_SANITIZE)
  target_compile_options(ishape PUBLIC -fsanitize=address,undefined -fno-sanitize-recover=all
                                       -fno-omit-frame-pointer)
  target_link_options(ishape PUBLIC -fsanitize=address,undefined)
endif()

if(ISHAPE_TESTS)
  enable_testing()
  add_executable(test_ishape tests/test_ishape.c)
  target_link_libraries(test_ishape PRIVATE ishape)
  set_target_properties(test_ishape PROPERTIES C_STANDARD 99 C_EXTENSIONS OFF)
  find_library(ISHAPE_LIBM m)
  if(ISHAPE_LIBM)
    target_link_libraries(test_ishape PRIVATE ${ISHAPE_LIBM})
  endif()
  file(GLOB _ishape_vectors "${ISHAPE_VECTORS_DIR}/*.txt")
  list(SORT _ishape_vectors)
  add_test(NAME ishape_c COMMAND test_ishape ${_ishape_vectors})
endif()

if(ISHAPE_FUZZ)
  if(NOT CMAKE_C_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "ISHAPE_FUZZ needs clang (libFuzzer)")
  endif()
  add_executable(fuzz_ishape fuzz/fuzz_ishape.c)
  target_link_libraries(fuzz_ishape PRIVATE ishape)
  target_compile_options(fuzz_ishape PRIVATE -fsanitize=fuzzer,address,undefined
                                             -fno-sanitize-recover=all)
  target_link_options(fuzz_ishape PRIVATE -fsanitize=fuzzer,address,undefined)
  target_compile_options(ishape PRIVATE -fsanitize=fuzzer-no-link,address,undefined
                                       -fno-sanitize-recover=all)
endif()
