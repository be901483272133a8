delaylab_add_plugin(ramp SOURCES ramp.cpp)
