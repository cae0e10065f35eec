find_package(GTest REQUIRED)

# Tests and scripts need the Debian interpreter, which has numpy, h5py and yt.
if(EXISTS /usr/bin/python3 AND NOT Python3_EXECUTABLE)
  set(Python3_EXECUTABLE /usr/bin/python3)
endif()
find_package(Python3 REQUIRED COMPONENTS Interpreter)
execute_process(COMMAND ${Python3_EXECUTABLE} -c "import numpy, h5py"
  RESULT_VARIABLE STARDAG_PYTHON_MODULES_MISSING OUTPUT_QUIET ERROR_QUIET)
if(STARDAG_PYTHON_MODULES_MISSING)
  message(FATAL_ERROR "${Python3_EXECUTABLE} lacks numpy/h5py (Debian: python3-numpy python3-h5py); "
    "point -DPython3_EXECUTABLE at an interpreter that has them")
endif()

# Every test process gets a temporary directory of its own (tools/private_tmpdir.sh): Open
# MPI's session files of processes started at once must not share one.
set(STARDAG_PRIVATE_TMPDIR ${CMAKE_CURRENT_SOURCE_DIR}/tools/private_tmpdir.sh)

# Unit tests: one executable per file, each test registered with ctest.
include(GoogleTest)
function(stardag_unit_test name)
  add_executable(${name} unit/${name}.cpp ${ARGN})
  target_link_libraries(${name} PRIVATE stardag_engine GTest::gtest stardag_warnings)
  target_include_directories(${name} PRIVATE ${CMAKE_SOURCE_DIR})
  # The modules' keys and kinds, installed before main (as the stardag executable does).
  target_compile_options(${name} PRIVATE -include ${CMAKE_CURRENT_SOURCE_DIR}/unit/modules_for_tests.hpp)
  # gtest_discover_tests runs the discovery and every test through this prefix.
  set_target_properties(${name} PROPERTIES CROSSCOMPILING_EMULATOR ${STARDAG_PRIVATE_TMPDIR})
  gtest_discover_tests(${name} PROPERTIES TIMEOUT 300 LABELS unit
    DISCOVERY_TIMEOUT 60)
endfunction()

# Every tests/unit/test_*.cpp is a test executable; those without a main() of their own get
# the MPI-aware one.
file(GLOB STARDAG_UNIT_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/unit/test_*.cpp)
foreach(file IN LISTS STARDAG_UNIT_TESTS)
  get_filename_component(name ${file} NAME_WE)
  file(STRINGS ${file} own_main REGEX "^int main\\(")
  if(own_main)
    stardag_unit_test(${name})
  else()
    stardag_unit_test(${name} unit/gtest_mpi_main.cpp)
  endif()
endforeach()

# MPI tests run several ranks on one machine, each with a timeout so a deadlock fails.
set(STARDAG_MPIEXEC ${STARDAG_PRIVATE_TMPDIR} ${MPIEXEC_EXECUTABLE} --oversubscribe --allow-run-as-root)
foreach(ranks 2 3)
  add_test(NAME mpi.hdf5_io.np${ranks}
    COMMAND ${STARDAG_MPIEXEC} -np ${ranks} $<TARGET_FILE:test_hdf5_io>)
  set_tests_properties(mpi.hdf5_io.np${ranks} PROPERTIES TIMEOUT 120 LABELS mpi)
  add_test(NAME mpi.domain.np${ranks}
    COMMAND ${STARDAG_MPIEXEC} -np ${ranks} $<TARGET_FILE:test_domain>)
  set_tests_properties(mpi.domain.np${ranks} PROPERTIES TIMEOUT 120 LABELS mpi)
endforeach()
foreach(ranks 1 2 3)
  add_test(NAME mpi.messages.np${ranks}
    COMMAND ${STARDAG_MPIEXEC} -np ${ranks} $<TARGET_FILE:test_messages>)
  set_tests_properties(mpi.messages.np${ranks} PROPERTIES TIMEOUT 120 LABELS mpi)
endforeach()

# End-to-end tests drive build/bin/stardag like a user does.
set(STARDAG_E2E_ENV "STARDAG=$<TARGET_FILE:stardag>;STARDAG_SOURCE=${CMAKE_SOURCE_DIR};PYTHON=${Python3_EXECUTABLE}")
function(stardag_e2e_test name script)
  add_test(NAME ${name} COMMAND ${STARDAG_PRIVATE_TMPDIR} ${Python3_EXECUTABLE}
    ${CMAKE_CURRENT_SOURCE_DIR}/e2e/${script} ${ARGN}
    WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
  set_tests_properties(${name} PROPERTIES ENVIRONMENT "${STARDAG_E2E_ENV}" TIMEOUT 300 LABELS e2e)
endfunction()

foreach(case IN ITEMS
    missing_config unreadable_config malformed_yaml unknown_key unknown_section wrong_type
    section_not_a_name
    duplicate_key duplicate_block_key duplicate_section config_is_device config_is_fifo
    config_too_large output_interval_below_tick output_interval_too_many output_times_too_many
    out_of_range_negative_end end_before_begin zero_threads bad_set_syntax bad_choice
    missing_ic_file relative_ic_file ic_file_is_directory absolute_ic_file garbage_hdf5
    truncated_hdf5 missing_dataset nan_in_ic infinite_in_ic
    count_mismatch_hdf5 gadget_bad_marker gadget_truncated gadget_count_mismatch
    gadget_huge_count
    missing_end_time missing_softening periodic_without_box output_time_outside unknown_problem
    unknown_generator_parameter nonpositive_softening tolerance_out_of_range
    gravity_in_rectangular_box output_first_without_interval gamma_not_above_one
    nonpositive_neighbours negative_internal_energy negative_density zero_mass_gas
    smoothing_length_cannot_converge ids_too_large_for_births)
  stardag_e2e_test(bad_input.${case} bad_input.py ${case})
endforeach()
stardag_e2e_test(cli.help_and_version cli.py help_and_version)
stardag_e2e_test(cli.ic_and_run_every_problem cli.py every_problem)
stardag_e2e_test(cli.outputs_and_statistics cli.py outputs_and_statistics)
stardag_e2e_test(cli.output_times_cleared cli.py output_times_cleared)
stardag_e2e_test(cli.ids_beyond_birth_range cli.py ids_beyond_birth_range)
stardag_e2e_test(io.round_trip_formats round_trip.py)
# 10,000 output times: /Parameters/output.times too long for an attribute.
stardag_e2e_test(io.long_parameters long_parameters.py)
foreach(case IN ITEMS open_box_yt periodic_wrap)
  stardag_e2e_test(io.snapshot_box_${case} snapshot_box.py ${case})
endforeach()
stardag_e2e_test(docs.every_key_documented docs_check.py)
stardag_e2e_test(tests.private_session_directories private_tmpdir.py)
foreach(case IN ITEMS earlier_run concurrent signals)
  stardag_e2e_test(run.${case} run_control.py ${case})
endforeach()
set_property(TEST run.signals APPEND PROPERTY ENVIRONMENT "MPIEXEC=${MPIEXEC_EXECUTABLE}")
set_property(TEST run.signals APPEND PROPERTY LABELS mpi)
stardag_e2e_test(engine.threads_give_identical_snapshots determinism.py plummer)
# SPH (with wake-ups and the limiter; with max_step 0.01 the cold gas sleeps until the force
# loops' signals, raised by several tasks at once, wake it; SWIFT's limiter margin of 2), and
# SPH with gravity.
stardag_e2e_test(engine.threads_give_identical_snapshots_sph determinism.py
  "sedov:ics.n=16&output.times=[0.01,0.05]"
  "sedov:ics.n=16&time.max_step=0.01&hydro.max_bin_difference=2&output.times=[0.01,0.05]"
  "evrard:ics.n=12&time.end=1.5")
stardag_e2e_test(engine.task_traces traces.py)
foreach(case IN ITEMS accelerations lattice plummer plummer_default_steps)
  stardag_e2e_test(gravity.${case} gravity.py ${case})
endforeach()
# SPH test problems against exact solutions (scripts/hydro/*.py analyse the runs).
foreach(case IN ITEMS sod sod_lattice sedov wake_ups evrard gresho lattice_density start_snapshot
                     swift_layout missing_smoothing_lengths reference_sph cold_gas)
  stardag_e2e_test(hydro.${case} hydro.py ${case})
endforeach()
set_tests_properties(hydro.sod hydro.sod_lattice hydro.evrard hydro.gresho hydro.swift_layout
                     hydro.reference_sph
                     PROPERTIES TIMEOUT 180)
set_tests_properties(hydro.sedov PROPERTIES TIMEOUT 240)
set_tests_properties(hydro.lattice_density PROPERTIES TIMEOUT 120)
set_property(TEST engine.task_traces APPEND PROPERTY ENVIRONMENT "MPIEXEC=${MPIEXEC_EXECUTABLE}")
stardag_e2e_test(mpi.run_on_several_ranks mpi_run.py)
set_property(TEST mpi.run_on_several_ranks APPEND PROPERTY ENVIRONMENT "MPIEXEC=${MPIEXEC_EXECUTABLE}")
set_property(TEST mpi.run_on_several_ranks PROPERTY TIMEOUT 300)
set_property(TEST mpi.run_on_several_ranks APPEND PROPERTY LABELS mpi)
# A snapshot write onto a full disk (a small tmpfs, or a file size limit) on 1 and 2 ranks.
stardag_e2e_test(io.full_disk full_disk.py)
set_property(TEST io.full_disk APPEND PROPERTY ENVIRONMENT "MPIEXEC=${MPIEXEC_EXECUTABLE}")
set_property(TEST io.full_disk PROPERTY TIMEOUT 300)
set_property(TEST io.full_disk APPEND PROPERTY LABELS mpi)
# The distributed engine against one rank: halo exchange, domains, METIS, failures.
foreach(case IN ITEMS sedov sleepers gravity evrard ic_file reproducible failure clustered
                     guesses duplicate_ids)
  stardag_e2e_test(mpi.physics_${case} mpi_physics.py ${case})
  set_property(TEST mpi.physics_${case} APPEND PROPERTY ENVIRONMENT "MPIEXEC=${MPIEXEC_EXECUTABLE}")
  set_property(TEST mpi.physics_${case} PROPERTY TIMEOUT 300)
  set_property(TEST mpi.physics_${case} APPEND PROPERTY LABELS mpi)
endforeach()

# Births (the example spawning module): IDs, threads, ranks, migration, mass.
foreach(case IN ITEMS ids threads ranks mass)
  stardag_e2e_test(births.${case} births.py ${case})
  set_property(TEST births.${case} APPEND PROPERTY ENVIRONMENT "MPIEXEC=${MPIEXEC_EXECUTABLE}")
  set_property(TEST births.${case} PROPERTY TIMEOUT 120)
endforeach()
set_property(TEST births.ids births.ranks APPEND PROPERTY LABELS mpi)

# Benchmarks (Google Benchmark) are built but never run by ctest: run them on purpose,
# e.g. build/bin/bench_scheduling. Each tests/benchmarks/bench_*.cpp is one executable.
if(STARDAG_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
  file(GLOB STARDAG_BENCHMARKS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/benchmarks/bench_*.cpp)
  foreach(file IN LISTS STARDAG_BENCHMARKS)
    get_filename_component(name ${file} NAME_WE)
    add_executable(${name} ${file})
    target_link_libraries(${name} PRIVATE stardag_engine benchmark::benchmark stardag_warnings)
    target_include_directories(${name} PRIVATE ${CMAKE_SOURCE_DIR})
    target_compile_options(${name} PRIVATE -include ${CMAKE_CURRENT_SOURCE_DIR}/unit/modules_for_tests.hpp)
  endforeach()
endif()
