# Procedural yarn model of Chapter 5.4: parameters, the hierarchical generator, fibers.
add_library(knit_yarn STATIC fiber.cpp yarn_params.cpp generator.cpp flyaways.cpp sampler.cpp yarn_io.cpp)
target_link_libraries(knit_yarn PUBLIC knit_core Eigen3::Eigen)
