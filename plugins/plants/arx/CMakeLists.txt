delaylab_add_plugin(arx SOURCES arx.cpp)
