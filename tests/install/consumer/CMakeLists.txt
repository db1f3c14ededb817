# A program outside the project, built against an installed sqgrasp by
# tests/install/install_test.sh: find_package(sqgrasp) and its imported targets.
cmake_minimum_required(VERSION 3.22)
project(sqgrasp_consumer LANGUAGES CXX)
find_package(sqgrasp 0.1 REQUIRED)
add_executable(consumer consumer.cpp)
target_link_libraries(consumer PRIVATE sqgrasp::pipeline)
