# A program built against the installed library: proves find_package(swarmpc) works.
cmake_minimum_required(VERSION 3.20)
project(swarmpc_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
find_package(swarmpc REQUIRED)
add_executable(consumer ../fly_point_to_point.cc)
target_link_libraries(consumer PRIVATE swarmpc::swarmpc)
