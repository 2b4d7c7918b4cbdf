# The store of freed mesh blocks (saddle/mesh.hpp, detail::allocate_block).
saddle_add_test(test_core_block_store test_block_store.cpp)
