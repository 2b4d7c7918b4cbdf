# The pool of worker arenas (src/core/arenas.hpp).
saddle_add_test(test_core_arenas test_arenas.cpp)
