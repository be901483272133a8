delaylab_add_plugin(fopdt SOURCES fopdt.cpp)
