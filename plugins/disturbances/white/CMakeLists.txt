delaylab_add_plugin(white SOURCES white.cpp)
