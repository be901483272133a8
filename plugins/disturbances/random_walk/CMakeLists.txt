delaylab_add_plugin(random_walk SOURCES random_walk.cpp)
