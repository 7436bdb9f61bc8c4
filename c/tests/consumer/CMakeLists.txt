# A project that uses an installed ishape, as a firmware or application build would:
#   cmake -S c/tests/consumer -B build -DCMAKE_PREFIX_PATH=<install prefix>
cmake_minimum_required(VERSION 3.15)
project(ishape_consumer LANGUAGES C)
find_package(ishape 0.1 REQUIRED)
add_executable(consumer main.c)
target_link_libraries(consumer PRIVATE ishape::ishape)
