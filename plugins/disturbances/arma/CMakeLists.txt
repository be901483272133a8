delaylab_add_plugin(arma SOURCES arma.cpp)
