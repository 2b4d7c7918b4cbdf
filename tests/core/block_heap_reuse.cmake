# A mesh block too large for the store is served again by the C library's heap (own
# executable: it sets glibc's mmap and trim thresholds for the whole process).
saddle_add_test(test_core_block_heap_reuse test_block_heap_reuse.cpp)
