cmake_minimum_required(VERSION 3.22)
project(form2fit VERSION 0.1.0 LANGUAGES CXX)
include(GNUInstallDirs)
# `make install` and cpack do not build first (the install and package tests run on a built tree).
set(CMAKE_SKIP_INSTALL_ALL_DEPENDENCY ON)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
# The static libraries also go into the Python extension (python/), a shared object.
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()
set(CMAKE_CXX_FLAGS_RELWITHDEBINFO "-O2 -g1 -DNDEBUG")

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(mujoco REQUIRED)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs features2d)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(fmt REQUIRED)
find_package(tinyobjloader REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(POLYCLIPPING REQUIRED IMPORTED_TARGET polyclipping)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)  # form2fit inspect's server (libcpp-httplib-dev)
find_package(GTest REQUIRED)
find_package(benchmark REQUIRED)
find_package(Threads REQUIRED)
find_package(ZLIB REQUIRED)  # nn/torch_archive: the CRCs of a weight file's deflated records
find_package(Torch REQUIRED)  # Debian's libtorch-dev, or a CUDA libtorch given by -DTorch_DIR

add_compile_options(-Wall -Wextra -Wno-unused-parameter)
option(FORM2FIT_WERROR "Warnings are errors (CI's build: .ci/run)" OFF)
if(FORM2FIT_WERROR)
  add_compile_options(-Werror)
endif()
# Hardening builds (docs/RELIABILITY.md), with clang: scripts/sanitize.sh runs the test suite
# under AddressSanitizer + UndefinedBehaviorSanitizer, scripts/fuzz.sh the libFuzzer targets of
# fuzz/ (which need every library compiled with the fuzzer's coverage too). Both use one build
# folder, build-sanitize/, configured with both options.
option(FORM2FIT_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer (clang)" OFF)
option(FORM2FIT_FUZZ "Build the libFuzzer targets of fuzz/ (clang; implies FORM2FIT_SANITIZE)" OFF)
if(FORM2FIT_FUZZ)
  set(FORM2FIT_SANITIZE ON)
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()
if(FORM2FIT_SANITIZE)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "FORM2FIT_SANITIZE and FORM2FIT_FUZZ need clang (-DCMAKE_CXX_COMPILER=clang++-14)")
  endif()
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

# One static library per module; sources are every .cc in the module folder (tests live in test/).
# Installed and exported as form2fit::<module> (cmake/form2fitConfig.cmake.in).
# DEPS are public (their headers appear in the module's headers), PRIVATE_DEPS only in its .cc
# files (libtorch in nn, MuJoCo in sim).
function(form2fit_module name)
  cmake_parse_arguments(M "" "" "DEPS;PRIVATE_DEPS" ${ARGN})
  file(GLOB srcs CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/src/form2fit/${name}/*.cc)
  if(srcs)
    add_library(form2fit_${name} STATIC ${srcs})
    set(scope PUBLIC)
  else()  # header-only module (interfaces)
    add_library(form2fit_${name} INTERFACE)
    set(scope INTERFACE)
  endif()
  add_library(form2fit::${name} ALIAS form2fit_${name})
  set_target_properties(form2fit_${name} PROPERTIES EXPORT_NAME ${name})
  target_include_directories(form2fit_${name} ${scope} $<BUILD_INTERFACE:${CMAKE_SOURCE_DIR}/src>
                             $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  target_link_libraries(form2fit_${name} ${scope} ${M_DEPS})
  if(M_PRIVATE_DEPS)
    target_link_libraries(form2fit_${name} PRIVATE ${M_PRIVATE_DEPS})
  endif()
  install(TARGETS form2fit_${name} EXPORT form2fitTargets ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
endfunction()

# The data the tool ships (kit library, trained models) is found beside the binary
# (common/data_dir.h): PREFIX/share/form2fit when installed, build/share/form2fit here, whose
# entries link to the source's folders.
set(form2fit_data_dirs kits models)
file(MAKE_DIRECTORY ${CMAKE_BINARY_DIR}/share/form2fit)
foreach(d ${form2fit_data_dirs})
  file(CREATE_LINK ${CMAKE_SOURCE_DIR}/${d} ${CMAKE_BINARY_DIR}/share/form2fit/${d} SYMBOLIC)
endforeach()
install(DIRECTORY ${form2fit_data_dirs} DESTINATION ${CMAKE_INSTALL_DATADIR}/form2fit)
# The version, and the data folder of the configured prefix for programs of other projects.
configure_file(${CMAKE_SOURCE_DIR}/cmake/install_dirs.h.in ${CMAKE_BINARY_DIR}/generated/form2fit/common/install_dirs.h @ONLY)

form2fit_module(common DEPS Eigen3::Eigen nlohmann_json::nlohmann_json fmt::fmt Threads::Threads)
# The commit a binary was built from, stamped at build time (common/version.h).
set(commit_stamp ${CMAKE_BINARY_DIR}/generated/form2fit/common/commit_stamp.h)
add_custom_target(form2fit_commit_stamp
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${CMAKE_SOURCE_DIR} -DOUT=${commit_stamp} -P ${CMAKE_SOURCE_DIR}/cmake/commit_stamp.cmake
  BYPRODUCTS ${commit_stamp} VERBATIM)
add_dependencies(form2fit_common form2fit_commit_stamp)
target_include_directories(form2fit_common PRIVATE ${CMAKE_BINARY_DIR}/generated)
form2fit_module(geometry DEPS form2fit_common PkgConfig::POLYCLIPPING tinyobjloader::tinyobjloader)
form2fit_module(perception DEPS form2fit_geometry ${OpenCV_LIBS})
# The sensor model's per-pixel loops are written branch-free for the vectoriser, which -O2's cost
# model leaves alone (a structured-light frame: 13 -> 9 ms, docs/BENCHMARKS.md).
# The heightmap's flying-pixel filter likewise.
set_source_files_properties(${CMAKE_SOURCE_DIR}/src/form2fit/perception/sensor_profile.cc ${CMAKE_SOURCE_DIR}/src/form2fit/perception/heightmap.cc
                            PROPERTIES COMPILE_OPTIONS "$<$<NOT:$<CONFIG:Debug>>:-O3;-fno-trapping-math>")
form2fit_module(kits DEPS form2fit_geometry)  # kit files, kit geometry, kits make: no physics
form2fit_module(robot DEPS form2fit_geometry)
form2fit_module(data DEPS form2fit_perception)
form2fit_module(sim DEPS form2fit_perception form2fit_robot form2fit_kits PRIVATE_DEPS mujoco::mujoco)
form2fit_module(nn DEPS form2fit_data PRIVATE_DEPS ${TORCH_LIBRARIES} ZLIB::ZLIB)
# One translation unit for nn's sources: libtorch's headers (five of its files include them) are
# parsed once instead of once per file (docs/BENCHMARKS.md, "A full fresh build").
set_target_properties(form2fit_nn PROPERTIES UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE 0)
form2fit_module(planning DEPS form2fit_nn)
form2fit_module(collect DEPS form2fit_sim form2fit_data form2fit_nn Threads::Threads)
form2fit_module(eval DEPS form2fit_sim form2fit_planning form2fit_nn form2fit_data form2fit_collect)
form2fit_module(learn DEPS form2fit_eval form2fit_collect form2fit_nn)
form2fit_module(inspect DEPS form2fit_eval form2fit_planning form2fit_data form2fit_nn PRIVATE_DEPS PkgConfig::HTTPLIB Threads::Threads)
# The inspector's page, compiled in (cmake/embed_assets.cmake): nothing is read from disk or fetched at run time.
set(inspect_assets_dir ${CMAKE_SOURCE_DIR}/src/form2fit/inspect/assets)
file(GLOB inspect_assets RELATIVE ${inspect_assets_dir} CONFIGURE_DEPENDS ${inspect_assets_dir}/*.html ${inspect_assets_dir}/*.js ${inspect_assets_dir}/*.css)
list(SORT inspect_assets)
set(inspect_asset_files ${inspect_assets})
list(TRANSFORM inspect_asset_files PREPEND ${inspect_assets_dir}/)
string(REPLACE ";" "|" inspect_assets_arg "${inspect_assets}")
set(inspect_assets_cc ${CMAKE_BINARY_DIR}/generated/form2fit/inspect/assets.cc)
add_custom_command(OUTPUT ${inspect_assets_cc}
  COMMAND ${CMAKE_COMMAND} -DDIR=${inspect_assets_dir} -DASSETS=${inspect_assets_arg} -DOUT=${inspect_assets_cc} -P ${CMAKE_SOURCE_DIR}/cmake/embed_assets.cmake
  DEPENDS ${inspect_asset_files} ${CMAKE_SOURCE_DIR}/cmake/embed_assets.cmake VERBATIM)
target_sources(form2fit_inspect PRIVATE ${inspect_assets_cc})

file(GLOB app_srcs CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/src/form2fit/apps/*.cc)
add_executable(form2fit ${app_srcs})
target_link_libraries(form2fit PRIVATE form2fit_collect form2fit_eval form2fit_learn form2fit_inspect CLI11::CLI11)
# The CLI, the benchmarks and the Python extension as one translation unit each: CLI11's,
# pybind11's and libtorch's headers are parsed once per program instead of once per file
# (docs/BENCHMARKS.md, "A full fresh build").
set_target_properties(form2fit PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}
                      UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE 0)
install(TARGETS form2fit RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

# Public headers (the CLI's and the tests' stay out), the CMake package and the Debian package.
install(DIRECTORY ${CMAKE_SOURCE_DIR}/src/form2fit DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}
        FILES_MATCHING PATTERN "*.h" PATTERN "test" EXCLUDE PATTERN "apps" EXCLUDE
        PATTERN "networks.h" EXCLUDE PATTERN "losses.h" EXCLUDE PATTERN "process_group.h" EXCLUDE)  # nn's own, with libtorch in them
include(CMakePackageConfigHelpers)
set(form2fit_cmake_dir ${CMAKE_INSTALL_LIBDIR}/cmake/form2fit)
install(EXPORT form2fitTargets NAMESPACE form2fit:: DESTINATION ${form2fit_cmake_dir})
configure_package_config_file(${CMAKE_SOURCE_DIR}/cmake/form2fitConfig.cmake.in ${CMAKE_BINARY_DIR}/form2fitConfig.cmake
                              INSTALL_DESTINATION ${form2fit_cmake_dir} PATH_VARS CMAKE_INSTALL_DATADIR)
write_basic_package_version_file(${CMAKE_BINARY_DIR}/form2fitConfigVersion.cmake COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_BINARY_DIR}/form2fitConfig.cmake ${CMAKE_BINARY_DIR}/form2fitConfigVersion.cmake DESTINATION ${form2fit_cmake_dir})
set(CPACK_PACKAGE_NAME form2fit)
set(CPACK_PACKAGE_CONTACT "form2fit developers <form2fit-dev@localhost>")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "Form2Fit kit assembly learned from disassembly: CLI, C++ libraries, kits and models")
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_SECTION science)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)  # Depends from the linked shared libraries (dpkg-shlibdeps)
# libtorch's BLAS (the reference one is 25x slower); numpy for the Python package's arrays.
set(CPACK_DEBIAN_PACKAGE_RECOMMENDS "libopenblas0-pthread, python3-numpy")
# What a project building on the installed libraries needs besides (cmake/form2fitConfig.cmake.in).
set(CPACK_DEBIAN_PACKAGE_SUGGESTS "cmake, libtorch-dev, libmujoco-dev, libqhull-dev, libopencv-dev, libeigen3-dev, libpolyclipping-dev, libtinyobjloader-dev, nlohmann-json3-dev, libfmt-dev")
include(CPack)

# Tests: one executable per module, labelled by module (sim tests also carry "sim").
enable_testing()
include(GoogleTest)
function(form2fit_tests name label)
  file(GLOB tsrcs CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/src/form2fit/${name}/test/*_test.cc)
  if(tsrcs)
    add_executable(${name}_test ${tsrcs})
    target_link_libraries(${name}_test PRIVATE form2fit_${name} GTest::gtest_main)
    # One translation unit per module's tests: GoogleTest's and the modules' headers are parsed
    # once instead of once per file (the tests keep their helpers in distinct names for it).
    set_target_properties(${name}_test PROPERTIES UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE 0)
    target_compile_definitions(${name}_test PRIVATE FORM2FIT_SOURCE_DIR="${CMAKE_SOURCE_DIR}")  # test data
    if(ARGN)  # the module's private dependencies, for tests that look inside it
      target_link_libraries(${name}_test PRIVATE ${ARGN})
    endif()
    gtest_discover_tests(${name}_test PROPERTIES LABELS "${label}" DISCOVERY_TIMEOUT 60)
  endif()
endfunction()
form2fit_tests(common unit)
form2fit_tests(geometry unit)
form2fit_tests(perception unit)
form2fit_tests(kits unit)
form2fit_tests(robot unit)
form2fit_tests(data unit)
form2fit_tests(nn nn ${TORCH_LIBRARIES} form2fit_planning)  # losses_test: the mined winners against the planner
form2fit_tests(planning unit)
form2fit_tests(sim sim mujoco::mujoco)
form2fit_tests(collect sim)
form2fit_tests(eval sim)
form2fit_tests(learn sim)
form2fit_tests(inspect unit PkgConfig::HTTPLIB)  # server_test talks HTTP to it with httplib's client

# CLI tests run the built tool the way a user does.
add_test(NAME cli COMMAND ${CMAKE_SOURCE_DIR}/scripts/cli_test.sh ${CMAKE_BINARY_DIR}/form2fit)
set_tests_properties(cli PROPERTIES LABELS "cli")
# Training killed with SIGKILL at random points (checkpoint writes included), resumed each time,
# ends with the uninterrupted run's weights.
add_test(NAME kill COMMAND ${CMAKE_SOURCE_DIR}/scripts/kill_test.sh ${CMAKE_BINARY_DIR}/form2fit)
set_tests_properties(kill PROPERTIES LABELS "cli")
# Data-parallel training on loopback: train --nprocs 2 and torchrun against one process, a killed
# rank and --resume of the job, a hung rank stopping the others, the refusals.
add_test(NAME distributed COMMAND ${CMAKE_SOURCE_DIR}/scripts/distributed_test.sh ${CMAKE_BINARY_DIR}/form2fit)
set_tests_properties(distributed PROPERTIES LABELS "cli")
# Collection and training on a file system that fills up (a small tmpfs in a mount namespace):
# one clear error, nothing half-written, and --resume once there is space gives the files of a run
# that never ran out.
add_test(NAME inspect_browser COMMAND ${CMAKE_SOURCE_DIR}/scripts/inspect_browser_test.sh ${CMAKE_BINARY_DIR}/form2fit
         ${CMAKE_BINARY_DIR}/test_output/inspect)
set_tests_properties(inspect_browser PROPERTIES LABELS "browser")
add_test(NAME full_disk COMMAND ${CMAKE_SOURCE_DIR}/scripts/full_disk_test.sh ${CMAKE_BINARY_DIR}/form2fit)
set_tests_properties(full_disk PROPERTIES LABELS "cli")
# The installed tree: relocatable, and a project of its own (examples/plan_heightmap) builds
# against it with find_package(form2fit) and plans with a shipped model.
# The Debian package (cpack -G DEB): its dependencies, its contents, and its tool run unpacked.
# Both check the Python package too, which sanitizer builds do not make (below).
if(NOT FORM2FIT_SANITIZE)
  add_test(NAME install COMMAND ${CMAKE_SOURCE_DIR}/scripts/install_test.sh ${CMAKE_BINARY_DIR})
  set_tests_properties(install PROPERTIES LABELS "cli" RESOURCE_LOCK build_install)
  add_test(NAME package COMMAND ${CMAKE_SOURCE_DIR}/scripts/package_test.sh ${CMAKE_BINARY_DIR})
  set_tests_properties(package PROPERTIES LABELS "cli" RESOURCE_LOCK build_install)
endif()

# The Python package (python/CMakeLists.txt): BUILD/python/form2fit, its pytest tests. Not in
# sanitizer builds: Debian's interpreter is not instrumented (the sanitizers' runtime would have to
# be preloaded into it), and the package calls the libraries the C++ tests already cover.
if(NOT FORM2FIT_SANITIZE)
  add_subdirectory(python)
endif()
if(FORM2FIT_FUZZ)
  add_subdirectory(fuzz)
endif()

file(GLOB bench_srcs CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/bench/*_bench.cc)
if(bench_srcs)
  add_executable(form2fit_bench ${bench_srcs})
  target_link_libraries(form2fit_bench PRIVATE form2fit_sim form2fit_planning form2fit_inspect benchmark::benchmark_main ${TORCH_LIBRARIES} mujoco::mujoco)
  target_compile_definitions(form2fit_bench PRIVATE FORM2FIT_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  set_target_properties(form2fit_bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}
                        UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE 0)  # one unit, as the CLI
endif()
