delaylab_add_plugin(tf SOURCES tf.cpp)
