# Host-only C (simulation models) and their tests against the real core_c drivers.
#   cmake -S host/csrc -B build/host_csrc && cmake --build build/host_csrc && ctest --test-dir build/host_csrc
# core_c is built as a subproject (its own unit tests are off here; they run from core_c/). The warning
# flags are read from core_c's SG_WARNINGS so both trees build with the same ones.
cmake_minimum_required(VERSION 3.16)
project(slipgrip_host_csrc C)

set(CMAKE_C_STANDARD 99)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

set(SG_CORE_DIR ${CMAKE_CURRENT_SOURCE_DIR}/../../core_c)
set(SG_BUILD_TESTS OFF CACHE BOOL "Build the core_c unit tests" FORCE)
add_subdirectory(${SG_CORE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/core_c)
get_directory_property(SG_WARNINGS DIRECTORY ${SG_CORE_DIR} DEFINITION SG_WARNINGS)
if(NOT SG_WARNINGS)
  message(FATAL_ERROR "could not read SG_WARNINGS from core_c/CMakeLists.txt")
endif()

# Simulation models (host only, never in firmware).
set(SG_HOST_SIM_MODULES sim_paw3205 plant_friction plant_object sim_netft sim_board sim_motor sim_gripper sim_velsense
    plant_gripper slip servo servo_lockstep)
list(TRANSFORM SG_HOST_SIM_MODULES PREPEND ${CMAKE_CURRENT_SOURCE_DIR}/)
list(TRANSFORM SG_HOST_SIM_MODULES APPEND .c)
add_library(sg_host_sim STATIC ${SG_HOST_SIM_MODULES})
target_include_directories(sg_host_sim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_options(sg_host_sim PRIVATE ${SG_WARNINGS})
find_package(Threads REQUIRED)
target_link_libraries(sg_host_sim PUBLIC sg_core m Threads::Threads)

enable_testing()
file(GLOB SG_HOST_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test/test_*.c)
foreach(src ${SG_HOST_TEST_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_include_directories(${name} PRIVATE ${SG_CORE_DIR}/test)
  target_link_libraries(${name} PRIVATE sg_host_sim sg_core)
  target_compile_options(${name} PRIVATE ${SG_WARNINGS})
  add_test(NAME ${name} COMMAND ${name})
  set_tests_properties(${name} PROPERTIES TIMEOUT 120 FAIL_REGULAR_EXPRESSION "FAIL ")
endforeach()

# test_servo_io counts the servo thread's read() calls on a pty (a read of an empty terminal is what it must
# never do): the linker sends the library's read calls to the test's __wrap_read.
target_link_options(test_servo_io PRIVATE -Wl,--wrap=read)
