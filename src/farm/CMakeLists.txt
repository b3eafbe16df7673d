# The batch farm, in two libraries:
#   knit_farm_run: what runs one job (job lists, state files, the done check, child processes);
#                  it links no image or render library, since its runner starts once per job.
#   knit_farm:     sweeps (validated by the scene reader), the local pool, the Slurm backend and
#                  collect (contact sheets through OpenImageIO).
add_library(knit_farm_run STATIC manifest.cpp state.cpp process.cpp task.cpp image_meta.cpp)
target_link_libraries(knit_farm_run PUBLIC knit_core nlohmann_json::nlohmann_json)

add_library(knit_farm STATIC sweep.cpp local_pool.cpp slurm.cpp collect.cpp)
target_link_libraries(knit_farm
  PUBLIC knit_farm_run
  PRIVATE knit_scene knit_stitch OpenImageIO::OpenImageIO)
