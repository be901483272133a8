delaylab_add_plugin(sopdt SOURCES sopdt.cpp)
