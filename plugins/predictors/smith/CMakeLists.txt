delaylab_add_plugin(smith SOURCES smith.cpp)
