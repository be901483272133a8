delaylab_add_plugin(predictive SOURCES predictive.cpp)
