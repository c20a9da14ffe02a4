# A separate project that uses the installed stagvio package.
cmake_minimum_required(VERSION 3.16)
project(stagvio_consumer LANGUAGES CXX)
find_package(stagvio 0.1 CONFIG REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE stagvio::stagvio)
