delaylab_add_plugin(lqg SOURCES lqg.cpp)
