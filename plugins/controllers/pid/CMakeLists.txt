delaylab_add_plugin(pid SOURCES pid.cpp)
