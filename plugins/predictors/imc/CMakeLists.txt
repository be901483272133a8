delaylab_add_plugin(imc SOURCES imc.cpp)
