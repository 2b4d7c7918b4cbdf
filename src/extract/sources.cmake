set(extract_SOURCES pipeline.cpp extract.cpp smooth.cpp closed.cpp stream.cpp array_order.cpp)
