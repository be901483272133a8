delaylab_add_plugin(ipdt SOURCES ipdt.cpp)
