# A project of its own on form2fit's installed libraries: plans one assembly step with a trained
# model on a heightmap folder, as `form2fit plan` does.
#   cmake -S examples/plan_heightmap -B build-example -DCMAKE_PREFIX_PATH=PREFIX
#   cmake --build build-example && build-example/plan_heightmap MODEL HEIGHTMAP_DIR
cmake_minimum_required(VERSION 3.22)
project(plan_heightmap LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

find_package(form2fit 0.1 REQUIRED)
add_executable(plan_heightmap main.cc)
target_link_libraries(plan_heightmap PRIVATE form2fit::planning)
