# Examples: a simulation that steers through the C++ client, and the C API
# compiled as C.
add_executable(bent_tube_sim bent_tube_sim.cc)
target_link_libraries(bent_tube_sim PRIVATE vopt_client vopt_io vopt_plot Threads::Threads)

add_executable(c_api_example c_api_example.c)
set_source_files_properties(c_api_example.c PROPERTIES LANGUAGE C)
set_target_properties(c_api_example PROPERTIES C_STANDARD 99 LINKER_LANGUAGE CXX)
target_link_libraries(c_api_example PRIVATE vopt_client)

# The same simulation under MPI, steering in situ (mpirun -n 4
# bent_tube_sim_mpi): built with the MPI engine.
if(TARGET vopt_engine_mpi)
  add_executable(bent_tube_sim_mpi bent_tube_sim_mpi.cc)
  target_link_libraries(bent_tube_sim_mpi PRIVATE vopt_engine_mpi vopt_client)
endif()
