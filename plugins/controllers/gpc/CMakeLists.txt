delaylab_add_plugin(gpc SOURCES gpc.cpp)
