delaylab_add_plugin(kfp SOURCES kfp.cpp)
