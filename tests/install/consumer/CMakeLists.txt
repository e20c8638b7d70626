# A tiny program built against an installed magmap with find_package.
cmake_minimum_required(VERSION 3.25)
project(magmap_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
find_package(magmap 0.1 REQUIRED)
add_executable(consumer main.cc)
target_link_libraries(consumer PRIVATE magmap::navcore)
