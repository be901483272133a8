delaylab_add_plugin(mkfp SOURCES mkfp.cpp)
