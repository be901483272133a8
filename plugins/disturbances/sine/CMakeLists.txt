delaylab_add_plugin(sine SOURCES sine.cpp)
