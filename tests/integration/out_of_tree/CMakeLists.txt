# An out-of-tree delaylab plugin, exactly as docs/plugin-guide.md tells a plugin author
# to write it: find the installed package, call delaylab_add_plugin().
cmake_minimum_required(VERSION 3.25)
project(my_gain_predictor LANGUAGES CXX)

find_package(delaylab CONFIG REQUIRED)
enable_testing()
# CHECK: a ctest that runs `delaylab check-plugin` on the built library
delaylab_add_plugin(my_gain_predictor SOURCES my_gain_predictor.cpp CHECK)
