cmake_minimum_required(VERSION 3.25)
project(smoothed_predictor CXX)
find_package(delaylab CONFIG REQUIRED)
delaylab_add_plugin(smoothed SOURCES smoothed.cpp)
