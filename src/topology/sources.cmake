set(topology_SOURCES)
