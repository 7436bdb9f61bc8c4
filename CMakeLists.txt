# The whole project: the standalone C library (c/, usable on its own) and, when built by
# scikit-build-core (pip install .), its cffi binding inputshaping._ishape_c.
cmake_minimum_required(VERSION 3.15)
project(inputshaping LANGUAGES C)

set(ISHAPE_TESTS OFF CACHE BOOL "Build the ishape C tests")
# the C library's own install() rules (lib/, include/ of a prefix) do not belong in a wheel
set(ISHAPE_INSTALL OFF)
add_subdirectory(c)

if(SKBUILD)
  find_package(Python REQUIRED COMPONENTS Interpreter Development.Module)
  set(_binding_c "${CMAKE_CURRENT_BINARY_DIR}/_ishape_c.c")
  add_custom_command(
    OUTPUT "${_binding_c}"
    COMMAND "${Python_EXECUTABLE}" "${CMAKE_CURRENT_SOURCE_DIR}/src/inputshaping/_cffi_build.py"
            "${_binding_c}"
    DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/src/inputshaping/_cffi_build.py"
            "${CMAKE_CURRENT_SOURCE_DIR}/c/include/ishape.h"
            "${CMAKE_CURRENT_SOURCE_DIR}/src/inputshaping/_kernels/crane_rk4.h"
    VERBATIM)
  # kernels of the Python package only (not part of the C library): the batch crane RK4
  set(_kernels "${CMAKE_CURRENT_SOURCE_DIR}/src/inputshaping/_kernels")
  python_add_library(_ishape_c MODULE WITH_SOABI "${_binding_c}" "${_kernels}/crane_rk4.c")
  target_include_directories(_ishape_c PRIVATE "${_kernels}")
  target_link_libraries(_ishape_c PRIVATE ishape)
  if(CMAKE_C_COMPILER_ID MATCHES "GNU|Clang")
    # the library's flags; no fused multiply-add: the same arithmetic as the numpy reference
    set_source_files_properties("${_kernels}/crane_rk4.c" PROPERTIES COMPILE_OPTIONS
      "-std=c99;-O3;-ffp-contract=off;-Wall;-Wextra;-pedantic;-Wshadow;-Wconversion")
  endif()
  install(TARGETS _ishape_c LIBRARY DESTINATION inputshaping)
  # the C library's header and sources ship inside the package, for firmware builds:
  # inputshaping.c_include() and inputshaping.c_sources() find them there
  install(FILES c/include/ishape.h DESTINATION inputshaping/c/include)
  file(GLOB _ishape_sources "${CMAKE_CURRENT_SOURCE_DIR}/c/src/*.c"
       "${CMAKE_CURRENT_SOURCE_DIR}/c/src/*.h")
  install(FILES ${_ishape_sources} DESTINATION inputshaping/c/src)
endif()
