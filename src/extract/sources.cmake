set(extract_SOURCES pipeline.cpp extract.cpp closed.cpp)
