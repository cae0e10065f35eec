# stardag_tasks: the task graph of a step over oneTBB flow graph, its MPI messages (a thread
# of their own) and its profiler.
find_package(Threads REQUIRED)
file(GLOB STARDAG_TASKS_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(stardag_tasks ${STARDAG_TASKS_SOURCES})
target_include_directories(stardag_tasks PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(stardag_tasks
  PUBLIC TBB::tbb MPI::MPI_CXX Threads::Threads stardag_core
  PRIVATE stardag_warnings nlohmann_json::nlohmann_json)
