# The batch farm: job lists (jobs.jsonl), sweeps, a local process pool and the Slurm backend.
add_library(knit_farm STATIC manifest.cpp sweep.cpp state.cpp process.cpp task.cpp local_pool.cpp slurm.cpp collect.cpp)
target_link_libraries(knit_farm
  PUBLIC knit_core nlohmann_json::nlohmann_json
  PRIVATE knit_render knit_stitch OpenImageIO::OpenImageIO)
