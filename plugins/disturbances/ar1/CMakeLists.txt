delaylab_add_plugin(ar1 SOURCES ar1.cpp)
