delaylab_add_plugin(drift SOURCES drift.cpp)
