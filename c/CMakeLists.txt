# The ishape C99 library: a static library usable on its own (add_subdirectory(c)) or as part
# of the Python package's build. Options:
#   ISHAPE_TESTS     build the C tests and register them with CTest (default ON at top level)
#   ISHAPE_FUZZ      build the libFuzzer harness (clang only)
#   ISHAPE_SANITIZE  build everything with AddressSanitizer and UndefinedBehaviorSanitizer
#   ISHAPE_INSTALL   install() rules (default ON at top level): the static library, ishape.h, a
#                    CMake package (find_package(ishape) -> target ishape::ishape) and ishape.pc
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
option(ISHAPE_INSTALL "Install the library, header, CMake package and pkg-config file"
       ${_ishape_top})
set(ISHAPE_VECTORS_DIR "${CMAKE_CURRENT_SOURCE_DIR}/../tests/vectors"
    CACHE PATH "Folder of the shared test vectors")

include(GNUInstallDirs)
add_library(ishape STATIC
  src/digital_f64.c src/digital_f32.c src/sos_f64.c src/sos_f32.c src/multi_f64.c
  src/multi_f32.c src/sched_f64.c src/sched_f32.c src/tv_f64.c src/tv_f32.c src/multi_sse2.c src/multi_avx2.c
  src/digital_simd.c)
add_library(ishape::ishape ALIAS ishape)
target_include_directories(ishape PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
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
  # the scheduled tables, time-varying delays and multi-channel calls, on tests/vectors/sched/
  add_executable(test_sched tests/test_sched.c)
  target_link_libraries(test_sched PRIVATE ishape)
  set_target_properties(test_sched PROPERTIES C_STANDARD 99 C_EXTENSIONS OFF)
  if(ISHAPE_LIBM)
    target_link_libraries(test_sched PRIVATE ${ISHAPE_LIBM})
  endif()
  file(GLOB _ishape_sched_vectors "${ISHAPE_VECTORS_DIR}/sched/*.txt")
  list(SORT _ishape_sched_vectors)
  add_test(NAME ishape_sched COMMAND test_sched ${_ishape_sched_vectors})
endif()

if(ISHAPE_FUZZ)
  if(NOT CMAKE_C_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "ISHAPE_FUZZ needs clang (libFuzzer)")
  endif()
  # fuzz_ishape_large: the float32 time-varying delays on 2^24- and 2^26-sample buffers alone
  foreach(_fuzz fuzz_ishape fuzz_ishape_large)
    add_executable(${_fuzz} fuzz/fuzz_ishape.c)
    target_link_libraries(${_fuzz} PRIVATE ishape)
    target_compile_options(${_fuzz} PRIVATE -fsanitize=fuzzer,address,undefined
                                             -fno-sanitize-recover=all)
    target_link_options(${_fuzz} PRIVATE -fsanitize=fuzzer,address,undefined)
  endforeach()
  target_compile_definitions(fuzz_ishape_large PRIVATE ISHAPE_FUZZ_LARGE)
  target_compile_options(ishape PRIVATE -fsanitize=fuzzer-no-link,address,undefined
                                       -fno-sanitize-recover=all)
endif()

if(ISHAPE_INSTALL)
  include(CMakePackageConfigHelpers)
  set(_cmake_dir "${CMAKE_INSTALL_LIBDIR}/cmake/ishape")
  install(TARGETS ishape EXPORT ishapeTargets
          ARCHIVE DESTINATION "${CMAKE_INSTALL_LIBDIR}"
          INCLUDES DESTINATION "${CMAKE_INSTALL_INCLUDEDIR}")
  install(FILES include/ishape.h DESTINATION "${CMAKE_INSTALL_INCLUDEDIR}")
  install(EXPORT ishapeTargets NAMESPACE ishape:: DESTINATION "${_cmake_dir}")
  configure_package_config_file(cmake/ishapeConfig.cmake.in
    "${CMAKE_CURRENT_BINARY_DIR}/ishapeConfig.cmake" INSTALL_DESTINATION "${_cmake_dir}")
  write_basic_package_version_file("${CMAKE_CURRENT_BINARY_DIR}/ishapeConfigVersion.cmake"
    COMPATIBILITY SameMinorVersion)
  install(FILES "${CMAKE_CURRENT_BINARY_DIR}/ishapeConfig.cmake"
                "${CMAKE_CURRENT_BINARY_DIR}/ishapeConfigVersion.cmake"
          DESTINATION "${_cmake_dir}")
  # relative to the .pc file, so `cmake --install --prefix` anywhere gives a working file
  file(RELATIVE_PATH ISHAPE_PC_UP "/r/${CMAKE_INSTALL_LIBDIR}/pkgconfig" "/r")
  configure_file(cmake/ishape.pc.in "${CMAKE_CURRENT_BINARY_DIR}/ishape.pc" @ONLY)
  install(FILES "${CMAKE_CURRENT_BINARY_DIR}/ishape.pc"
          DESTINATION "${CMAKE_INSTALL_LIBDIR}/pkgconfig")
endif()
