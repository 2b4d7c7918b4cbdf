# A user's project: nothing but the installed saddle package.
cmake_minimum_required(VERSION 3.25)
project(saddle_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

find_package(saddle 0.1 REQUIRED)
add_executable(saddle_consumer main.cpp)
target_link_libraries(saddle_consumer PRIVATE saddle::saddle)
