set(assembly_SOURCES)
