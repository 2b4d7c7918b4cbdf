# verify's tests. The brute-force cross-check of analyze_cell is the long one (about a minute
# on two cores in Release); SADDLE_CROSSCHECK_CELLS overrides its cell count.
saddle_add_test(verify_cell_test analyze_cell_test.cpp cell_cases.cpp cell_cases_test.cpp brute_force.cpp)
saddle_add_test(verify_mesh_test verify_mesh_test.cpp test_mesher.cpp)
saddle_add_test(verify_peer_test peer_meshes_test.cpp)
saddle_add_test(verify_independence_test independence_test.cpp)
target_compile_definitions(verify_independence_test PRIVATE
  SADDLE_VERIFY_SOURCE_DIR="${PROJECT_SOURCE_DIR}/src/verify")
saddle_add_test(verify_parallel_test parallel_chunks_test.cpp)
saddle_add_test(verify_progress_test verify_progress_test.cpp)
# The self-intersection check, on hand-made meshes, the committed issue-9 cell mesh and through
# the program (it runs the built saddle binary, like the cli suite).
saddle_add_test(verify_self_intersections_test self_intersections_test.cpp test_mesher.cpp
  ${PROJECT_SOURCE_DIR}/tests/cli/cli_runner.cpp)
add_dependencies(verify_self_intersections_test saddle_cli)
# verify_mesh on strided volume views, and stop requests from its progress callback.
saddle_add_test(verify_view_test verify_view_test.cpp)
# The layer-by-layer count of the global partition against the full-grid union-find.
saddle_add_test(verify_global_partition_test global_partition_test.cpp test_mesher.cpp)
# VerifyOptions::memory_limit and verify_memory_estimate.
saddle_add_test(verify_memory_limit_test verify_memory_limit_test.cpp test_mesher.cpp)
# The streamed checks (VerifyOptions::memory_limit) against the in-memory report.
saddle_add_test(verify_streaming_test streaming_test.cpp test_mesher.cpp)
saddle_add_test(verify_spill_test spill_test.cpp test_mesher.cpp)
# How often build_work_mesh polls for a stop request (counted, not timed).
saddle_add_test(verify_work_mesh_polls_test work_mesh_polls_test.cpp)
# Streamed self-intersections on boxes: saddle's demo mesh (world frame), good and broken.
saddle_add_test(verify_streaming_boxes_test streaming_boxes_test.cpp)
# Broken meshes the slabs check whole: partitions that disagree, triangles across many layers.
saddle_add_test(verify_streamed_broken_test streamed_broken_test.cpp test_mesher.cpp)
