delaylab_add_plugin(none SOURCES none.cpp)
