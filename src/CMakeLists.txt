# The layers of src/, each a library whose include directory only its users see:
#   core/    the data every layer shares (config, units, particle store, cells, timeline,
#            snapshot headers): io/ links this and nothing above it
#   modules/ the physics families as the engine runs them on cells (gravity, hydro)
#   engine/  the run: step control, rebuilds, domains, the halo, the integrator, outputs
#   ics/     built-in initial conditions;  app/  the command line and main()
add_library(stardag_core
  core/config.cpp
  core/config_schema.cpp
  core/generator_schema.cpp
  core/particles.cpp
  core/peano_hilbert.cpp
  core/cells.cpp
  core/timeline.cpp
  core/birth_ids.cpp
)
target_include_directories(stardag_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/core/include)
target_link_libraries(stardag_core PUBLIC yaml-cpp fmt::fmt TBB::tbb PRIVATE stardag_warnings)
target_compile_definitions(stardag_core PUBLIC
  STARDAG_VERSION="${PROJECT_VERSION}" STARDAG_GIT_COMMIT="${STARDAG_GIT_COMMIT}")

add_library(stardag_engine
  engine/engine.cpp
  engine/simulation.cpp
  engine/rebuild.cpp
  engine/births.cpp
  engine/domains.cpp
  engine/order_leaves.cpp
  engine/smoothing_length_guess.cpp
  engine/halo_payloads.cpp
  engine/task_bodies.cpp
  engine/live_snapshot.cpp
  engine/trace_output.cpp
  engine/output_directory.cpp
  engine/stop_signals.cpp
  engine/domain.cpp
  engine/halo.cpp
  engine/particle_exchange.cpp
  modules/registry.cpp
  modules/gravity/gravity_keys.cpp
  modules/hydro/hydro_keys.cpp
  modules/example_spawning/example_spawning_keys.cpp
  modules/gravity/gravity_module.cpp
  modules/hydro/hydro_module.cpp
  modules/gravity/gravity_kinds.cpp
  modules/gravity/gravity_solver.cpp
  modules/hydro/hydro_kinds.cpp
  modules/hydro/hydro_solver.cpp
  modules/example_spawning/example_spawning_kinds.cpp
  modules/example_spawning/example_spawning_module.cpp
  ics/generators.cpp
  ics/glass.cpp
  ics/uniform.cpp
  ics/sod.cpp
  ics/sedov.cpp
  ics/evrard.cpp
  ics/gresho.cpp
  ics/plummer.cpp
  app/cli.cpp
)
target_include_directories(stardag_engine PUBLIC
  ${CMAKE_CURRENT_SOURCE_DIR}/engine/include
  ${CMAKE_CURRENT_SOURCE_DIR}/modules/include
  ${CMAKE_CURRENT_SOURCE_DIR}/app/include)
target_link_libraries(stardag_engine
  PUBLIC stardag_core stardag_io stardag_tasks stardag_physics MPI::MPI_CXX TBB::tbb CLI11::CLI11
  PRIVATE stardag_warnings GSL::gsl METIS::METIS)
